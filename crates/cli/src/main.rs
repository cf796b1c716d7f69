//! `handpose`: hand posture from optical motion-capture markers.
//!
//! The command line of `docs/cli.md`: `demo`, `synth`, `calibrate`, `track`, `inspect`,
//! `convert`, `model`, `view`, `evaluate`, `fill`. Exit status 0 on success, 2 on a usage error (clap's, or a value out
//! of range, or an output that is an input: [`ui::Usage`]), 1 on any other
//! error with one line on stderr: `handpose: error: <path>: <what>`.

mod cmd;
mod evaluate;
mod fill;
mod ui;
mod view;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// Hand posture from optical motion-capture markers: calibrate a scalable 27-DOF hand model
/// to a subject and track it through occlusions (after C.-C. Lien's scalable hand posture
/// analysis system).
#[derive(Debug, Parser)]
#[command(
    name = "handpose",
    version,
    propagate_version = true,
    max_term_width = 100
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// No progress bars and no summary on stdout (errors are still printed on stderr).
    #[arg(short, long, global = true)]
    quiet: bool,
}

/// Length unit of a marker file's numbers, overriding what the file says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Units {
    /// Millimetres.
    Mm,
    /// Centimetres.
    Cm,
    /// Metres.
    M,
    /// Inches.
    In,
}

impl Units {
    fn unit(self) -> handpose::markers::LengthUnit {
        use handpose::markers::LengthUnit as L;
        match self {
            Units::Mm => L::Millimetre,
            Units::Cm => L::Centimetre,
            Units::M => L::Metre,
            Units::In => L::Inch,
        }
    }
}

/// How a marker file is read.
#[derive(Debug, Clone, Copy, Args)]
struct ReadArgs {
    /// Unit of the file's coordinates, overriding the file's own (C3D POINT:UNITS, TRC
    /// Units; TSV and CSV are taken as mm). Everything is converted to mm.
    #[arg(long, value_enum, value_name = "UNIT")]
    units: Option<Units>,
}

impl ReadArgs {
    fn unit(&self) -> Option<handpose::markers::LengthUnit> {
        self.units.map(Units::unit)
    }
}

/// Left or right hand.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum HandSide {
    /// Right hand (the model's own frame).
    Right,
    /// Left hand (the model mirrored in x).
    Left,
}

impl HandSide {
    fn side(self) -> handpose::kinematics::Side {
        match self {
            HandSide::Right => handpose::kinematics::Side::Right,
            HandSide::Left => handpose::kinematics::Side::Left,
        }
    }
}

/// Synthetic motion patterns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum MotionArg {
    /// Open hand → fist → open, repeated, with some wrist motion (a calibration sequence).
    Grasp,
    /// One digit at a time flexes and extends; the others rest.
    Fingers,
    /// Spreading and closing the fingers.
    Abduction,
    /// Wrist translation and rotation with the hand at rest.
    Wrist,
    /// A blend of all of them.
    Mixed,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Synthesise a subject and a grasping sequence with occlusions and ghost points,
    /// calibrate on it, track it, and write everything `track` writes plus the calibrated
    /// model, the synthetic input and its truth into DIR. Needs no input file.
    #[command(after_help = "Example:\n  handpose demo -o handpose-demo")]
    Demo {
        /// Output directory.
        #[arg(short, long, value_name = "DIR", default_value = "handpose-demo")]
        output: PathBuf,
    },
    /// Write a synthetic marker file (format from the extension: .trc .tsv .c3d .csv) of a
    /// random subject, and with --truth its ground truth.
    #[command(
        after_help = "Examples:\n  handpose synth -o take.c3d --truth truth.json --seed 7 --occlusions 5\n  handpose synth -o take.trc --markerset lien7 --motion mixed --frames 600 --rate 60"
    )]
    Synth(SynthArgs),
    /// Scale calibration on a grasping sequence: writes the calibrated model (MODEL.json)
    /// and a per-digit calibration plot next to it (MODEL.calibration.png and .svg).
    #[command(
        after_help = "Examples:\n  handpose calibrate take.c3d -o subject.json\n  handpose calibrate recording.tsv -o subject.json --frames 0..1500 --markerset glove13"
    )]
    Calibrate(CalibrateArgs),
    /// Track every frame and write joints.csv, markers.csv, report.json, pose.bvh,
    /// fit_error.png/.svg and posture.png/.svg into DIR. Several inputs, or a directory of
    /// marker files, are tracked in parallel, each into DIR/<file stem>/.
    #[command(
        after_help = "Examples:\n  handpose track take.c3d --model subject.json -o out\n  handpose track recording.tsv --model subject.json -o out --unlabeled\n  handpose track takes/ --model subject.json -o out --paper"
    )]
    Track(TrackArgs),
    /// Write an interactive 3-D page of a tracked recording (DIR/view.html, self-contained):
    /// skeleton, observed and predicted markers, fit error and events over time, joint angles.
    #[command(after_help = "Example:\n  handpose view out --model subject.json")]
    View(view::ViewArgs),
    /// Inject gaps with known truth into a labeled recording, track it, and report
    /// identification, the hidden markers' error and the joint deviation beside baselines.
    #[command(
        after_help = "Examples:\n  handpose evaluate recording.tsv --model subject.json\n  handpose evaluate recording.tsv --model subject.json --decimate 10 --unlabeled --distractors --seed 3 --json"
    )]
    Evaluate(evaluate::EvaluateArgs),
    /// Fill every gap of the marker set's markers up to --max-gap-s from both sides (the
    /// subject's coupling between markers, the model's digit chains, the marker's own path),
    /// never moving an observed sample; write FILLED with the filled samples marked as
    /// computed and FILLED's <stem>.gaps.csv (marker, first frame, length, method, estimated
    /// error).
    #[command(
        after_help = "Examples:\n  handpose fill recording.tsv --model subject.json -o filled.trc\n  handpose fill take.c3d --model subject.json -o filled.c3d --max-gap-s 0.5 --unlabeled"
    )]
    Fill(fill::FillArgs),
    /// Print a marker file's rate, frames, units, first frame and the gaps of every marker.
    #[command(after_help = "Example:\n  handpose inspect recording.tsv --json")]
    Inspect {
        /// The marker file (.c3d, .tsv, .trc, .csv).
        #[arg(value_name = "MARKERS")]
        input: PathBuf,
        /// Print JSON: {rate_hz, frames, units, first_frame_in_file, markers: [{name,
        /// missing_frames, gaps, longest_gap}]}.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Convert between the marker formats (.c3d .tsv .trc .csv, from the extensions).
    #[command(after_help = "Example:\n  handpose convert recording.tsv recording.c3d")]
    Convert {
        /// Input marker file.
        #[arg(value_name = "IN")]
        input: PathBuf,
        /// Output marker file (written whole or not at all).
        #[arg(value_name = "OUT")]
        output: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Print the default hand model (RON, or the MODEL.json schema with --json), or a
    /// shipped marker set with --markerset.
    #[command(
        after_help = "Examples:\n  handpose model > average.ron\n  handpose model --json > average.json\n  handpose model --markerset glove13"
    )]
    Model {
        /// Print JSON instead of RON.
        #[arg(long)]
        json: bool,
        /// Print this marker set (lien7, dorsum3-tips, glove13, or a RON file) instead of the model.
        #[arg(long, value_name = "NAME")]
        markerset: Option<String>,
        /// Print the model of this hand.
        #[arg(long, value_enum, default_value = "right")]
        hand: HandSide,
        /// Write the model as an OpenSim model (.osim) instead of printing it: bodies per
        /// segment, the 27 DOF as coordinates (the names of joints.mot), the marker set's
        /// markers on their bodies.
        #[arg(long, value_name = "OUT.osim")]
        osim: Option<PathBuf>,
        /// With --osim: the (calibrated) model to write, as `calibrate` writes it
        /// (default: the average hand of --hand); its marker set unless --markerset.
        #[arg(long, value_name = "MODEL.json", requires = "osim")]
        model: Option<PathBuf>,
    },
}

#[derive(Debug, Args)]
struct SynthArgs {
    /// The marker file to write (.trc .tsv .c3d .csv). Ghost points, if any, are extra
    /// columns ghost_01, ghost_02, ...
    #[arg(short, long, value_name = "MARKERS")]
    output: PathBuf,
    /// Also write the ground truth: the subject's model (the MODEL.json schema) and the
    /// true joint angles of every frame.
    #[arg(long, value_name = "TRUTH.json")]
    truth: Option<PathBuf>,
    /// Seed of every random choice (subject, motion variation, noise, occlusions, ghosts).
    #[arg(long, default_value_t = handpose::synth::SynthParams::default().seed, value_name = "N")]
    seed: u64,
    /// Number of frames.
    #[arg(long, default_value_t = 1000, value_name = "N")]
    frames: usize,
    /// Sampling rate, Hz.
    #[arg(long, default_value_t = 100.0, value_name = "HZ")]
    rate: f64,
    /// Marker set: lien7, dorsum3-tips, glove13 or a marker-set RON file.
    #[arg(long, default_value = handpose::kinematics::BuiltinMarkerSet::Glove13.name(), value_name = "NAME|FILE")]
    markerset: String,
    /// Which hand.
    #[arg(long, value_enum, default_value = "right")]
    hand: HandSide,
    /// The subject's scales: `random` (drawn from --seed) or a MODEL.json whose
    /// digits.<name>.scales are used.
    #[arg(long, default_value = "random", value_name = "random|FILE.json")]
    scales: String,
    /// Standard deviation of the Gaussian noise per coordinate, mm.
    #[arg(
        long = "noise-mm",
        default_value_t = handpose::synth::SynthParams::default().noise_mm,
        value_name = "F"
    )]
    noise_mm: f64,
    /// Number of occlusion intervals (0.1–0.3 s each; tips are likelier).
    #[arg(long, default_value_t = handpose::synth::SynthParams::default().occlusions, value_name = "N")]
    occlusions: usize,
    /// Largest number of ghost points per frame (a third of them persistent distractors).
    #[arg(long, default_value_t = handpose::synth::SynthParams::default().ghosts, value_name = "N")]
    ghosts: usize,
    /// The motion.
    #[arg(long, value_enum, default_value = "grasp")]
    motion: MotionArg,
}

#[derive(Debug, Args)]
struct CalibrateArgs {
    /// The grasping sequence (.c3d, .tsv, .trc, .csv).
    #[arg(value_name = "MARKERS")]
    input: PathBuf,
    /// The calibrated model to write.
    #[arg(short, long, value_name = "MODEL.json")]
    output: PathBuf,
    /// Marker set: lien7, dorsum3-tips, glove13 or a RON file (default: the shipped set that
    /// best matches the file's labels; `Subject:` prefixes are ignored).
    #[arg(long, value_name = "NAME|FILE")]
    markerset: Option<String>,
    /// Which hand.
    #[arg(long, value_enum, default_value = "right")]
    hand: HandSide,
    /// Frames to calibrate on, A..B (0-based, B exclusive; A.. and ..B allowed).
    #[arg(long, value_name = "A..B")]
    frames: Option<String>,
    /// Seed of the genetic search.
    #[arg(long, default_value_t = 0, value_name = "N")]
    seed: u64,
    #[command(flatten)]
    read: ReadArgs,
}

#[derive(Debug, Args)]
struct TrackArgs {
    /// Marker files (.c3d, .tsv, .trc, .csv) or directories of them.
    #[arg(value_name = "MARKERS", required = true)]
    inputs: Vec<PathBuf>,
    /// The (calibrated) model, as `calibrate` writes it.
    #[arg(long, value_name = "MODEL.json")]
    model: PathBuf,
    /// Output directory (one subdirectory per input when there are several).
    #[arg(short, long, value_name = "DIR")]
    output: PathBuf,
    /// Marker set: lien7, dorsum3-tips, glove13 or a RON file (default: the model's
    /// calibrated set when the file has its markers, else the shipped set that best matches
    /// the labels).
    #[arg(long, value_name = "NAME|FILE")]
    markerset: Option<String>,
    /// Also write the markers with the predicted samples (marked as computed) to FILE
    /// (.c3d .tsv .trc .csv), besides DIR/markers_filled.<input's extension>.
    #[arg(long = "markers-out", value_name = "FILE")]
    markers_out: Option<PathBuf>,
    /// Trust the file's labels in the first frame only: every later frame is an anonymous
    /// set of points (all columns, hand or not), identified by path coherence and
    /// assignment; points of no hand marker are rejected.
    #[arg(long)]
    unlabeled: bool,
    /// Exact inverse kinematics: the closed form refined by Newton steps (the default).
    #[arg(long, conflicts_with = "paper")]
    exact: bool,
    /// The paper's quadratic solution functions (its figures' mode).
    #[arg(long)]
    paper: bool,
    /// Seed of the wrist search (modGA) and of the shuffling of unlabeled points.
    #[arg(long, default_value_t = handpose::tracking::TrackerParams::default().seed, value_name = "N")]
    seed: u64,
    /// Identification: the paper's greedy mapping or the optimal one-to-one assignment.
    #[arg(long, value_enum, default_value = "optimal")]
    assignment: AssignmentArg,
    /// Identification: largest cost (mm) at which a point may be given to a marker.
    #[arg(
        long = "gate-mm",
        value_name = "F",
        default_value_t = handpose::tracking::TrackerParams::default().gate_mm
    )]
    gate_mm: f64,
    /// Identification: cost (mm) of an occluded marker and of a ghost point.
    #[arg(
        long = "ghost-cost-mm",
        value_name = "F",
        default_value_t = handpose::tracking::TrackerParams::default().ghost_cost_mm
    )]
    ghost_cost_mm: f64,
    /// Fit each digit to all its seen markers, tip and link markers (the default; kept for
    /// scripts that pass it).
    #[arg(long = "fit-link-markers", conflicts_with = "tips_only")]
    fit_link_markers: bool,
    /// Solve each digit from its tip marker alone (the paper's method), ignoring link markers
    /// except for identification.
    #[arg(long = "tips-only")]
    tips_only: bool,
    /// Also write DIR/view.html, the interactive 3-D page of the result (see `handpose view`).
    #[arg(long)]
    view: bool,
    /// The offline (two-sided) estimate: every gap filled from both sides first (as
    /// `handpose fill`, gaps up to --max-gap-s), then the filled file tracked; report.json's
    /// `offline` says so. Needs labels (not with --unlabeled).
    #[arg(long)]
    offline: bool,
    /// With --offline: longest gap to fill, seconds (default 1, as `handpose fill`); a longer
    /// gap is left to the tracker's causal prediction.
    #[arg(long = "max-gap-s", value_name = "S", requires = "offline")]
    max_gap_s: Option<f64>,
    /// With --offline: low-pass the finger joint angles zero-phase at F Hz (second-order
    /// Butterworth run forward and backward: fourth-order response, no lag; off by default).
    #[arg(long = "smooth-hz", value_name = "F", requires = "offline")]
    smooth_hz: Option<f64>,
    #[command(flatten)]
    read: ReadArgs,
}

/// The identification of unlabeled points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum AssignmentArg {
    /// The optimal one-to-one assignment (Kuhn–Munkres) with occluded and ghost costs.
    Optimal,
    /// The paper's mapping M: pairs of increasing cost, made one-to-one.
    Greedy,
}

/// The command line: `Cli`'s, with every subcommand displayed as `handpose` and every
/// option value allowed to be a negative number (`--seed -1` reaches the range check or
/// clap's "invalid value", never the `use '-- -1'` tip).
fn command() -> clap::Command {
    <Cli as clap::CommandFactory>::command().mut_subcommands(|s| {
        s.display_name("handpose").mut_args(|a| {
            if a.get_action().takes_values() {
                a.allow_negative_numbers(true)
            } else {
                a
            }
        })
    })
}

fn main() -> ExitCode {
    // `handpose track --version` says `handpose 0.1.0`, like `handpose --version`.
    let matches = command().get_matches();
    let cli = match <Cli as clap::FromArgMatches>::from_arg_matches(&matches) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    // Ctrl-C: remove the staging directories and the output directories this run created,
    // then exit 130 (the shell's status for SIGINT).
    let _ = ctrlc::set_handler(|| {
        handpose::io::atomic::remove_on_interrupt();
        eprintln!("handpose: interrupted; no partial output left");
        std::process::exit(130);
    });
    let ui = ui::Ui::new(cli.quiet);
    let result = match cli.command {
        Command::Demo { output } => cmd::demo(&output, &ui),
        Command::Synth(a) => cmd::synth(&a, &ui),
        Command::Calibrate(a) => cmd::calibrate(&a, &ui),
        Command::Track(a) => cmd::track(&a, &ui),
        Command::View(a) => view::view(&a, &ui),
        Command::Evaluate(a) => evaluate::run(&a, &ui),
        Command::Fill(a) => fill::run(&a, &ui),
        Command::Inspect { input, json, read } => cmd::inspect(&input, json, read.unit()),
        Command::Convert {
            input,
            output,
            read,
        } => cmd::convert(&input, &output, read.unit(), &ui),
        Command::Model {
            osim: Some(out),
            markerset,
            hand,
            model,
            ..
        } => cmd::osim(
            &out,
            model.as_deref(),
            markerset.as_deref(),
            hand.side(),
            &ui,
        ),
        Command::Model {
            json,
            markerset,
            hand,
            ..
        } => cmd::model(json, markerset.as_deref(), hand.side()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            ui::print_error(&e);
            if e.is::<ui::Usage>() {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

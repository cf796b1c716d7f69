//! What the user sees: progress bars on stderr (only on a terminal, never with --quiet),
//! summaries on stdout, and the one-line error.

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Output settings of one run.
pub struct Ui {
    /// `--quiet`: no bars, no summaries.
    pub quiet: bool,
    bars: bool,
    multi: MultiProgress,
}

impl Ui {
    /// Bars only when stderr is a terminal and not `--quiet`.
    pub fn new(quiet: bool) -> Ui {
        let bars = !quiet && std::io::stderr().is_terminal();
        let multi = MultiProgress::with_draw_target(if bars {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        });
        Ui { quiet, bars, multi }
    }

    /// A bar of `len` steps labelled `what` (hidden when bars are off).
    pub fn bar(&self, len: u64, what: &str) -> ProgressBar {
        if !self.bars {
            return ProgressBar::hidden();
        }
        let style = ProgressStyle::with_template(
            "{prefix:>12.bold} [{bar:30}] {pos}/{len} {msg} ({elapsed}, eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ");
        let pb = self.multi.add(ProgressBar::new(len));
        pb.set_style(style);
        pb.set_prefix(what.to_string());
        pb
    }

    /// A spinner for a step of unknown length (hidden when bars are off).
    pub fn spinner(&self, what: &str) -> ProgressBar {
        if !self.bars {
            return ProgressBar::hidden();
        }
        let pb = self.multi.add(ProgressBar::new_spinner());
        pb.set_style(
            ProgressStyle::with_template("{prefix:>12.bold} {spinner} {msg} ({elapsed})")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        pb.set_prefix(what.to_string());
        pb.enable_steady_tick(Duration::from_millis(120));
        pb
    }

    /// Prints a summary line on stdout unless `--quiet`.
    pub fn say(&self, line: &str) {
        if !self.quiet {
            self.multi.suspend(|| out(&format!("{line}\n")));
        }
    }
}

/// A usage error found after parsing (a value out of range, an output that is an input):
/// exit status 2, like clap's own.
#[derive(Debug)]
pub struct Usage(pub String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// A [`Usage`] error as an `anyhow::Error`.
pub fn usage(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(Usage(msg.into()))
}

/// The one-line message of `e`: its chain joined by `: `, leaving out a cause whose text
/// the message already holds (an error that prints its source would otherwise say it twice).
pub fn error_line(e: &anyhow::Error) -> String {
    let mut msg = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if msg.contains(&text) {
            continue;
        }
        if !msg.is_empty() {
            msg.push_str(": ");
        }
        msg.push_str(&text);
    }
    msg.replace(['\n', '\r'], " ")
}

/// Prints `handpose: error: <message>` as one line on stderr.
pub fn print_error(e: &anyhow::Error) {
    eprintln!("handpose: error: {}", error_line(e));
}

/// Prints `handpose: warning: <message>` as one line on stderr (also with `--quiet`).
pub fn warn(msg: &str) {
    eprintln!("handpose: warning: {}", msg.replace(['\n', '\r'], " "));
}

/// Writes `text` to stdout; a closed pipe (`handpose inspect x | head`) is not an error.
pub fn out(text: &str) {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    let _ = stdout
        .write_all(text.as_bytes())
        .and_then(|_| stdout.flush());
}

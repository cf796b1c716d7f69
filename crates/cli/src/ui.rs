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

/// Prints `handpose: error: <message>` as one line on stderr.
pub fn print_error(e: &anyhow::Error) {
    let msg = format!("{e:#}").replace(['\n', '\r'], " ");
    eprintln!("handpose: error: {msg}");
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

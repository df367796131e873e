//! The progress bar `simulate` and `render` show on stderr.

use indicatif::{ProgressBar, ProgressStyle};

/// A progress bar on stderr (hidden when stats go to stdout, or stderr is not a terminal).
pub fn progress_bar(len: u64, what: &str, hidden: bool) -> ProgressBar {
    let pb = if hidden {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(len)
    };
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({eta} left)")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

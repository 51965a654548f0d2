//! The progress bar of a training (hidden with `--quiet`, and by indicatif
//! itself when stderr is not a terminal).

use indicatif::{ProgressBar, ProgressStyle};

/// A bar over `target` episodes, `done` of them already finished.
pub fn bar(quiet: bool, target: u64, done: u64) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(target);
    let style =
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} episodes  {msg}")
            .map(|s| s.progress_chars("=> "))
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    bar.set_position(done);
    bar
}

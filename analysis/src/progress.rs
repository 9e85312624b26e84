//! Progress on stderr: a bar of runs, or of a command's stages. Shown
//! only when stderr is a terminal and `--quiet` is not given, so logs and
//! pipes never see it.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;

fn shown(quiet: bool) -> bool {
    !quiet && std::io::stderr().is_terminal()
}

/// A bar counting `total` runs.
pub fn runs(total: u64, quiet: bool) -> ProgressBar {
    bar(
        total,
        quiet,
        "{bar:40} {pos}/{len} runs, {elapsed} ({eta} left)",
    )
}

/// A bar counting `total` stages, the current one named by its message.
pub fn stages(total: u64, quiet: bool) -> ProgressBar {
    bar(total, quiet, "{bar:40} {pos}/{len} {msg} ({elapsed})")
}

fn bar(total: u64, quiet: bool, template: &str) -> ProgressBar {
    if !shown(quiet) {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(total);
    pb.set_style(ProgressStyle::with_template(template).expect("valid template"));
    pb
}

//! Progress bars for long runs: steps, simulated fraction, rate and ETA. Hidden when stderr
//! is not a terminal (CI logs), where runs print a line at their own output intervals instead.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// A bar over `total_steps` steps labelled `label`.
pub fn bar(total_steps: u64, label: &str) -> ProgressBar {
    let pb = ProgressBar::new(total_steps);
    if !std::io::stderr().is_terminal() {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    let style = ProgressStyle::with_template(
        "{msg:>10} [{elapsed_precise}] {wide_bar} {pos}/{len} steps {per_sec} ETA {eta}",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    pb.set_style(style);
    pb.set_message(label.to_string());
    pb
}

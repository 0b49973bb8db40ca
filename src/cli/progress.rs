//! The progress bar of the batch commands (`analyse`, `catalog`, `report`): files and bytes,
//! on stderr, updated from the worker threads; hidden when stderr is not a terminal.

use hydrobench_analyse::batch::Progress;
use indicatif::{ProgressBar, ProgressStyle};

/// A bar over the batch's bytes that also counts its files; `what` names the work
/// ("recordings", "catalogued").
pub fn bar(what: &str) -> ProgressBar {
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{bar:40}} {{msg}} {what}, {{binary_bytes}}/{{binary_total_bytes}} ({{eta}})"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// Moves `bar` to `p`.
pub fn show(bar: &ProgressBar, p: Progress) {
    bar.set_length(p.bytes_total);
    bar.set_position(p.bytes_done);
    bar.set_message(format!("{}/{}", p.files_done, p.files_total));
}

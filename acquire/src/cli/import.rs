//! `hydrobench-acquire import`: a candump -l log (file or standard input) into an MCAP
//! recording.

use anyhow::{Context, Result};
use std::path::Path;

use hydrobench_acquire::sink::output;
use hydrobench_acquire::source::CandumpSource;

use hydrobench_acquire::command::progress;
use hydrobench_acquire::command::setup::RunArgs;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// candump -l log, or - for standard input.
    input: String,
    /// Count and report malformed lines instead of stopping at the first.
    #[arg(long)]
    skip_bad: bool,
    #[command(flatten)]
    run: RunArgs,
}

/// Imports the log; on an error the frames before it are kept in a finished file.
pub fn run(a: Args) -> Result<()> {
    // (an existing --out is refused by the sink as it creates the file, right below)
    if a.input != "-" {
        output::refuse_input(Path::new(&a.input), &a.run.out, "--out")?;
    }
    let mut source = CandumpSource::open(&a.input, a.skip_bad)?;
    let stop = progress::stop_flag()?;
    let (mut sink, hub) = a.run.create_sink(&format!("candump:{}", a.input), false)?;
    let out = sink.out().to_owned();
    let total = if a.input == "-" {
        0
    } else {
        std::fs::metadata(&a.input).map_or(0, |m| m.len())
    };
    let bar = progress::bar("{bar:30} {bytes}/{total_bytes} {msg}");
    bar.set_length(total);
    let result = progress::into_recording(
        &mut source,
        &mut sink,
        &stop,
        &bar,
        false,
        hub.as_deref(),
        None,
    );
    bar.finish_and_clear();
    let outcome = match result {
        Ok(outcome) => outcome,
        Err(e) if hydrobench_acquire::command::setup::is_tare_refusal(&e) => {
            // the sink removed the file; finishing it has nothing left to do
            let _ = sink.finish();
            return Err(e.context(format!("importing {}", a.input)));
        }
        Err(e) => {
            let kept = sink.counters().map_or(0, |c| c.frames());
            return Err(match sink.finish() {
                Ok(_) => e.context(format!(
                    "importing {} ({kept} frames before the error are kept in {})",
                    a.input,
                    out.display()
                )),
                Err(e2) => e.context(format!(
                    "importing {} into {} (finishing the file also failed: {:#})",
                    a.input,
                    out.display(),
                    anyhow::Error::from(e2)
                )),
            });
        }
    };
    let (files, counters) = sink
        .finish()
        .with_context(|| format!("finishing {}", out.display()))?;
    for (line, reason) in outcome.bad_lines.iter().take(10) {
        status!("skipped line {line}: {reason}");
    }
    if counters.bad_lines > 0 {
        status!(
            "warning: {} malformed lines skipped (counted as bad_lines_skipped)",
            counters.bad_lines
        );
    }
    if outcome.stopped {
        status!("interrupted: the file holds what was imported so far");
    }
    progress::report_written(&files, &counters);
    Ok(())
}

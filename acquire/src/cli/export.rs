//! `hydrobench-acquire export`: a recording's raw frames and drop reports as a candump -l
//! log (replayable with canplayer).

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result};
use hydrobench_acquire::pipeline;
use hydrobench_acquire::reader::Recording;
use hydrobench_acquire::sink::CandumpSink;
use hydrobench_acquire::source::RecordingSource;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Recording.
    input: PathBuf,
    /// Output candump log.
    #[arg(long)]
    candump: PathBuf,
}

/// Writes the log; a damaged recording is exported as far as it reads, with a warning.
pub fn run(a: Args) -> Result<()> {
    let rec = Recording::open(&a.input)?;
    if let Some(d) = &rec.damage {
        status!("warning: {}: {d}", a.input.display());
    }
    let writing = || format!("writing {}", a.candump.display());
    let file = std::fs::File::create(&a.candump)
        .with_context(|| format!("creating {}", a.candump.display()))?;
    let mut sink = CandumpSink::new(file);
    let never = AtomicBool::new(false);
    pipeline::pump(
        &mut RecordingSource::new(&rec),
        &mut sink,
        &never,
        &mut |_| {},
    )
    .with_context(writing)?;
    let frames = sink.frames();
    sink.finish().with_context(writing)?;
    status!("wrote {frames} frames to {}", a.candump.display());
    Ok(())
}

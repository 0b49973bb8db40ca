//! `hydrobench-acquire export`: a recording's raw frames and drop reports as a candump -l
//! log (replayable with canplayer).

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result, bail};
use hydrobench_acquire::pipeline;
use hydrobench_acquire::reader::Recording;
use hydrobench_acquire::sink::{CandumpSink, output};
use hydrobench_acquire::source::RecordingSource;

use hydrobench_acquire::command::setup::ForceArgs;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Recording.
    input: PathBuf,
    /// Output candump log (never the input; an existing file is refused unless --force).
    #[arg(long)]
    candump: PathBuf,
    #[command(flatten)]
    force: ForceArgs,
}

/// Writes the log; a damaged recording is exported as far as it reads, with a warning
/// (an error when not one message could be read).
pub fn run(a: Args) -> Result<()> {
    output::refuse_input(&a.input, &a.candump, "--candump")?;
    a.force.refuse_existing(&a.candump)?;
    let rec = Recording::open(&a.input)?;
    if let Some(d) = &rec.damage {
        status!("warning: {}: {d}", a.input.display());
    }
    if let Some(u) = &rec.unsupported {
        status!("warning: {}: {u}", a.input.display());
    }
    let writing = || format!("writing {}", a.candump.display());
    let file = a.force.create(&a.candump)?;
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
    if rec.message_count == 0 {
        if let Some(u) = &rec.unsupported {
            bail!("no message of {} could be read: {u}", a.input.display());
        }
        if let Some(d) = rec.damage.as_ref().filter(|d| d.chunk_fault().is_some()) {
            bail!("no message of {} could be read: {d}", a.input.display());
        }
    }
    Ok(())
}

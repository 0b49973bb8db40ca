//! `hydrobench-acquire recover`: a damaged or unfinished recording rewritten as a valid
//! indexed file.

use std::io::BufWriter;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use hydrobench_acquire::sink::output;

use hydrobench_acquire::command::setup::ForceArgs;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Damaged recording.
    input: PathBuf,
    /// Output file (never the input; an existing file is refused unless --force).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    force: ForceArgs,
}

/// Copies what is readable into `--out` (never over the input).
pub fn run(a: Args) -> Result<()> {
    output::refuse_input(&a.input, &a.out, "--out")?;
    a.force.refuse_existing(&a.out)?;
    let bytes =
        std::fs::read(&a.input).with_context(|| format!("reading {}", a.input.display()))?;
    let file = a.force.create(&a.out)?;
    let (report, w) = hydrobench_acquire::recover::recover(&bytes, BufWriter::new(file))
        .with_context(|| format!("recovering {} into {}", a.input.display(), a.out.display()))?;
    w.into_inner()
        .map_err(|e| e.into_error())
        .and_then(|f| f.sync_all())
        .with_context(|| format!("writing {}", a.out.display()))?;
    status!(
        "recovered {} messages, {} attachments, {} metadata records of {} into {}; damage: {}{}",
        report.messages,
        report.attachments,
        report.metadata,
        a.input.display(),
        a.out.display(),
        report
            .damage
            .as_ref()
            .map_or_else(|| "none".to_owned(), ToString::to_string),
        report
            .unsupported
            .as_ref()
            .map_or_else(String::new, |u| format!("; {u}"))
    );
    if report.messages == 0 {
        if let Some(u) = &report.unsupported {
            bail!("no message of {} could be read: {u}", a.input.display());
        }
        if let Some(d) = report.damage.as_ref().filter(|d| d.chunk_fault().is_some()) {
            bail!("no message of {} could be read: {d}", a.input.display());
        }
    }
    Ok(())
}

//! `hydrobench-acquire record`: live SocketCAN interfaces into an MCAP file.

use anyhow::{Context, Result};
use hydrobench_acquire::source::{SocketCanOptions, SocketCanSource};

use super::progress;
use super::setup::RunArgs;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// SocketCAN interface, repeatable (--iface can0 --iface can1).
    #[arg(long = "iface", required = true)]
    ifaces: Vec<String>,
    /// Socket receive buffer (SO_RCVBUF) [bytes].
    #[arg(long)]
    rcvbuf: Option<usize>,
    #[command(flatten)]
    run: RunArgs,
}

/// Records until SIGINT/SIGTERM (or an interface fails), then finishes the file.
pub fn run(a: Args) -> Result<()> {
    let mut source = SocketCanSource::open(
        &a.ifaces,
        SocketCanOptions {
            rcvbuf: a.rcvbuf,
            idle_ms: None,
        },
    )?;
    let stop = progress::stop_flag()?;
    let out = &a.run.out;
    let (mut sink, hub) = a
        .run
        .create_sink(&format!("socketcan:{}", a.ifaces.join(",")), true)?;
    status!(
        "recording {} into {} (Ctrl-C to stop)",
        a.ifaces.join(", "),
        out.display()
    );
    let bar = progress::bar("{spinner} {elapsed_precise} {msg}");
    let result =
        progress::into_recording(&mut source, &mut sink, &stop, &bar, true, hub.as_deref());
    bar.finish_and_clear();
    let finished = sink.finish();
    result.map_err(|e| {
        if super::setup::is_tare_refusal(&e) {
            e
        } else {
            e.context(format!(
                "recording into {} (what was received so far is kept)",
                out.display()
            ))
        }
    })?;
    let (files, counters) = finished.with_context(|| format!("finishing {}", out.display()))?;
    progress::report_written(&files, &counters);
    Ok(())
}

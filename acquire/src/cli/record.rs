//! `hydrobench-acquire record`: live SocketCAN interfaces into an MCAP file. With a
//! `[canopen]` stand, the recorder is the bus's master-lite first: it reads the nodes by
//! SDO, then starts them and watches their heartbeat while it records.

use std::collections::BTreeMap;

use anyhow::{Context, Result};
use hydrobench_acquire::source::canopen::SocketCanBus;
use hydrobench_acquire::source::socketcan::SocketCanSender;
use hydrobench_acquire::source::{SocketCanOptions, SocketCanSource, Source};

use hydrobench_acquire::command::on_stop::ReportArgs;
use hydrobench_acquire::command::progress;
use hydrobench_acquire::command::setup::{RunArgs, apply_meta_pairs, start_canopen};
use hydrobench_acquire::cycles_live::LiveCycles;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// SocketCAN interface, repeatable (--iface can0 --iface can1). A CANopen stand's
    /// nodes are on the first.
    #[arg(long = "iface", required = true)]
    ifaces: Vec<String>,
    /// Socket receive buffer (SO_RCVBUF) [bytes].
    #[arg(long)]
    rcvbuf: Option<usize>,
    /// Write each CANopen node's producer heartbeat time (0x1017) to stand.toml's
    /// heartbeat_ms (default 100) where it differs, so that a lost node is noticed. Without
    /// it the recorder only reads the nodes and sends NMT Start.
    #[arg(long)]
    canopen_configure: bool,
    #[command(flatten)]
    run: RunArgs,
    #[command(flatten)]
    report: ReportArgs,
}

/// Records until SIGINT/SIGTERM (or an interface fails), then finishes the file; with
/// `--report-on-stop`, then writes its report.
pub fn run(a: Args) -> Result<()> {
    a.run.force.refuse_existing(&a.run.out)?;
    let report = a.report.prepare(a.run.force.force)?;
    let stop = progress::stop_flag()?;
    let live = a.run.live.open()?;
    let (dbc, stand_text, stand) = a.run.stand.load_text()?;
    a.run.trigger.check(&stand, a.run.tare.tare.is_some())?;
    let opts = SocketCanOptions {
        rcvbuf: a.rcvbuf,
        // a CANopen survey keeps SDO time-outs on idle ticks too
        idle_ms: stand.canopen.as_ref().map(|_| 20),
    };
    if a.canopen_configure && stand.canopen.is_none() {
        anyhow::bail!("--canopen-configure: the stand file has no [canopen] section");
    }
    let source = SocketCanSource::open(&a.ifaces, opts)?;
    let origin = format!("socketcan:{}", a.ifaces.join(","));
    let (mut source, files, extra): (Box<dyn Source>, _, _) = match &stand.canopen {
        None => {
            let files = a.run.stand.build(dbc, stand_text, stand)?;
            (Box::new(source), files, BTreeMap::new())
        }
        Some(config) => {
            let sender = SocketCanSender::open(&a.ifaces[0])?;
            let bus = SocketCanBus::new(source, sender);
            let where_ = format!("on {}", a.ifaces[0]);
            let config = config.clone();
            let (source, files, extra) = start_canopen(
                bus,
                &a.run.stand,
                &config,
                (dbc, stand_text, stand),
                &where_,
                a.canopen_configure,
                &stop,
            )?;
            (Box::new(source), files, extra)
        }
    };
    let (mut sink, hub) = a
        .run
        .create_sink_with(live, &files, &extra, &origin, true)?;
    let out = sink.out().to_owned();
    // the run metadata's keys the watch reads (`start_ns`) can only come from --meta here
    let mut meta = BTreeMap::new();
    apply_meta_pairs(&mut meta, &a.run.notes.meta)?;
    let tare = a.run.tare.meter(&files.stand)?;
    let mut cycles = LiveCycles::attach(&mut sink, &files.decoder, &meta, tare, hub.clone())?;
    status!(
        "recording {} into {} (Ctrl-C to stop)",
        a.ifaces.join(", "),
        out.display()
    );
    let bar = progress::bar("{spinner} {elapsed_precise} {msg}");
    let result = progress::into_recording(
        &mut *source,
        &mut sink,
        &stop,
        &bar,
        true,
        hub.as_deref(),
        cycles.as_mut(),
    );
    bar.finish_and_clear();
    if let Some(counters) = source.acquisition() {
        // a sink an error already closed has no file to add them to: the error says so
        let _ = sink.add_acquisition(counters);
    }
    let finished = sink.finish();
    result.map_err(|e| {
        if hydrobench_acquire::command::setup::is_tare_refusal(&e) {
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
    report.map_or(Ok(()), |r| r.run(&files))
}

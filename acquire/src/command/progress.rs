//! The pipeline with a progress display on stderr, and what a finished recording reports.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use super::recorder::RecordingStatus;
use crate::cycles_live::{LiveCycles, Watched};
use crate::live::Hub;
use crate::pipeline::{self, Outcome, Report};
use crate::sink::{Counters, Sink};
use crate::source::Source;
use crate::stand::Role;
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A progress bar with the indicatif template `style` on stderr, hidden when stderr is no
/// terminal.
pub fn bar(style: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    if let Ok(s) = ProgressStyle::with_template(style) {
        bar.set_style(s);
    }
    bar
}

/// A flag that SIGINT and SIGTERM set (SIGHUP, the next file, is the recorder's:
/// [`super::recorder::Recorder`]).
pub fn stop_flag() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .context("installing the signal handler")?;
    }
    Ok(stop)
}

/// [`pipeline::pump`] into a recording, with frames, rate, drops and error frames on `bar`;
/// when `live`, also the latest pressures and a warning per kernel drop; with a `hub`
/// (`--live`), the same figures for the live page; with `cycles`, each cycle analysed as it
/// ends (and those left when the source ends or fails, before the caller finishes the file).
pub fn into_recording<S: RecordingStatus>(
    source: &mut dyn Source,
    sink: &mut S,
    stop: &AtomicBool,
    bar: &ProgressBar,
    live: bool,
    hub: Option<&Hub>,
    cycles: Option<&mut LiveCycles>,
) -> Result<Outcome> {
    let mut watched = Watched::new(sink, cycles, bar);
    let outcome = pipeline::pump(source, &mut watched, stop, &mut |r| match r {
        Report::Progress {
            frames,
            rate,
            position,
            sink: watched,
        } => {
            let sink = watched.inner();
            let c = sink.counters();
            if let Some(hub) = hub {
                hub.publish_status(frames, rate, c);
            }
            let drops: u64 = c.map_or(0, |c| c.kernel_drops.iter().sum());
            let errs = c.map_or(0, |c| c.error_frames);
            let mut msg =
                format!("{frames} frames, {rate:.0}/s, drops {drops}, error frames {errs}");
            if live {
                for r in [Role::PPiston, Role::PRod, Role::PAccumulator, Role::PPump] {
                    if let Some(v) = sink.latest(r) {
                        msg.push_str(&format!(", {} {v:.3} MPa", r.key()));
                    }
                }
            }
            bar.set_message(msg);
            bar.set_position(position);
        }
        Report::Drop { dropped, total } => {
            if live {
                bar.suspend(|| status!("warning: kernel dropped {dropped} frames (total {total})"));
            }
        }
        Report::Notice(message) => bar.suspend(|| status!("notice: {message}")),
    });
    // what the watch still holds is written whether the source ended or failed; a sink
    // that an error closed has no file for it (that error is the one returned)
    if let Err(e) = watched.finish()
        && outcome.is_ok()
    {
        return Err(e.into());
    }
    Ok(outcome?)
}

/// [`pipeline::pump`] into any sink, the source's position on `bar`.
pub fn into_sink<S: Sink>(
    source: &mut dyn Source,
    sink: &mut S,
    stop: &AtomicBool,
    bar: &ProgressBar,
) -> Result<Outcome> {
    let outcome = pipeline::pump(source, sink, stop, &mut |r| match r {
        Report::Progress { position, .. } => bar.set_position(position),
        Report::Notice(message) => bar.suspend(|| status!("notice: {message}")),
        Report::Drop { .. } => {}
    })?;
    Ok(outcome)
}

/// The line that says what a finished recording holds.
pub fn report_written(files: &[PathBuf], counters: &Counters) {
    let names: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
    status!(
        "wrote {}: {} frames, {} kernel drops, {} error frames ({} bus-off), {} unknown-id frames, values: {} valid, {} error, {} not available, {} out of range, {} unknown mux",
        names.join(", "),
        counters.frames(),
        counters.kernel_drops.iter().sum::<u64>(),
        counters.error_frames,
        counters.bus_off,
        counters.unknown_id_frames,
        counters.values[0],
        counters.values[1],
        counters.values[2],
        counters.values[3],
        counters.values[4]
    );
}

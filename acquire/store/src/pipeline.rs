//! The one place where a source meets a sink: [`pump`] moves every event of a [`Source`]
//! into a [`Sink`] (frames, interfaces, drops, notices, skipped lines, idle ticks) until
//! the end of the stream, a stop request or an error. Every command of
//! `hydrobench-acquire` that moves frames uses it (`record`, `import`, `sim` into a file, a
//! log or onto a bus, `export`), and so does `hydrobench_stand::virtual_stand::record_run`: a
//! virtual-stand recording goes through exactly the path of a live one.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::Result;
use crate::sink::Sink;
use hydrobench_can::source::{Source, SourceEvent};

/// What [`pump`] tells its observer.
pub enum Report<'a, S: ?Sized> {
    /// About every 200 ms of wall time (and at idle).
    Progress {
        /// Frames written so far.
        frames: u64,
        /// Frames per second of wall time since the previous report.
        rate: f64,
        /// [`Source::position`].
        position: u64,
        /// The sink (e.g. its counters and latest values).
        sink: &'a S,
    },
    /// The kernel dropped frames (already handed to the sink).
    Drop {
        /// Dropped since the previous report.
        dropped: u32,
        /// Total on that socket.
        total: u32,
    },
    /// A notice from the source (already handed to the sink).
    Notice(&'a str),
}

/// How a [`pump`] ended (errors are returned as errors).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Outcome {
    /// Frames written.
    pub frames: u64,
    /// The first 1000 skipped lines: (line number, reason).
    pub bad_lines: Vec<(u64, String)>,
    /// `stop` was set before the source ended.
    pub stopped: bool,
}

/// Skipped lines kept in [`Outcome::bad_lines`] at most.
const BAD_LINES_KEPT: usize = 1000;

/// Moves events from `source` into `sink` until the end, `stop`, or an error. The sink
/// is not finished: the caller finishes it in every case, so that what was written
/// before an error is kept.
pub fn pump<S: Sink + ?Sized>(
    source: &mut dyn Source,
    sink: &mut S,
    stop: &AtomicBool,
    observe: &mut dyn FnMut(Report<'_, S>),
) -> Result<Outcome> {
    let mut out = Outcome::default();
    let mut last_draw = Instant::now();
    let mut frames_at_draw = 0u64;
    let mut events = 0u64;
    loop {
        if stop.load(Ordering::Relaxed) {
            out.stopped = true;
            return Ok(out);
        }
        let Some(event) = source.next_event()? else {
            return Ok(out);
        };
        events += 1;
        let mut idle = false;
        match event {
            SourceEvent::Interface { iface, name } => sink.interface(iface, &name)?,
            SourceEvent::Frame(f) => {
                sink.frame(&f)?;
                out.frames += 1;
            }
            SourceEvent::Drop {
                t_ns,
                iface,
                dropped,
                total,
            } => {
                sink.drop_report(t_ns, iface, dropped, total)?;
                observe(Report::Drop { dropped, total });
            }
            SourceEvent::BadLine { line, reason } => {
                sink.bad_line()?;
                if out.bad_lines.len() < BAD_LINES_KEPT {
                    out.bad_lines.push((line, reason));
                }
            }
            SourceEvent::Notice {
                t_ns,
                iface,
                message,
            } => {
                sink.notice(t_ns, iface, &message)?;
                observe(Report::Notice(&message));
            }
            SourceEvent::Idle => {
                sink.idle()?;
                idle = true;
            }
        }
        if idle || events & 0x3F == 0 {
            let dt = last_draw.elapsed();
            if dt >= Duration::from_millis(200) {
                let rate = (out.frames - frames_at_draw) as f64 / dt.as_secs_f64();
                frames_at_draw = out.frames;
                last_draw = Instant::now();
                observe(Report::Progress {
                    frames: out.frames,
                    rate,
                    position: source.position(),
                    sink,
                });
            }
        }
    }
}

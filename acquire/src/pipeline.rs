//! The one place where a source meets the sink: [`pump`] moves every event of a
//! [`Source`] into a [`FileSink`] (frames decoded and written, drops and notices on
//! `/events`, skipped lines counted) until the end of the stream, a stop request or an
//! error. `record`, `import`, `sim` and [`crate::virtual_stand::record_run`] all use it,
//! so a virtual-stand recording goes through exactly the path of a live one.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::sink::FileSink;
use crate::source::{Source, SourceEvent};
use crate::{Error, Result};

/// What [`pump`] tells its observer.
pub enum Report<'a> {
    /// About every 200 ms of wall time (and at idle).
    Progress {
        /// Frames written so far.
        frames: u64,
        /// Frames per second of wall time since the previous report.
        rate: f64,
        /// [`Source::position`].
        position: u64,
        /// The sink (counters, latest values).
        sink: &'a FileSink,
    },
    /// The kernel dropped frames (already written to `/events`).
    Drop {
        /// Dropped since the previous report.
        dropped: u32,
        /// Total on that socket.
        total: u32,
    },
    /// A notice from the source (already written to `/events`).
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

/// Moves events from `source` into `sink` until the end, `stop`, or an error. The sink
/// is not finished: the caller finishes it in every case, so that what was written
/// before an error is kept.
pub fn pump(
    source: &mut dyn Source,
    sink: &mut FileSink,
    stop: &AtomicBool,
    observe: &mut dyn FnMut(Report<'_>),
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
            SourceEvent::Interface { iface, name } => {
                let got = sink.add_interface(&name)?;
                if got != iface {
                    return Err(Error::Recording(format!(
                        "interface {name}: source index {iface}, sink index {got}"
                    )));
                }
            }
            SourceEvent::Frame(f) => {
                sink.write_frame(&f)?;
                out.frames += 1;
            }
            SourceEvent::Drop {
                t_ns,
                iface,
                dropped,
                total,
            } => {
                sink.write_drop(t_ns, iface, dropped, total)?;
                observe(Report::Drop { dropped, total });
            }
            SourceEvent::BadLine { line, reason } => {
                sink.count_bad_line()?;
                if out.bad_lines.len() < 1000 {
                    out.bad_lines.push((line, reason));
                }
            }
            SourceEvent::Notice {
                t_ns,
                iface,
                message,
            } => {
                sink.write_notice(t_ns, iface, &message)?;
                observe(Report::Notice(&message));
            }
            SourceEvent::Idle => {
                sink.tick()?;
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

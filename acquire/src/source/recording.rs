//! [`RecordingSource`]: a recording read back, played as a source (what `export` writes
//! as a candump log).

use crate::Result;
use hydrobench_can::source::{Source, SourceEvent};
use hydrobench_store::reader::{EventKind, Recording};

/// The interfaces, raw frames and drop reports of a [`Recording`], in time order: every
/// interface first, then the frames, each drop report before the first frame later than
/// it.
pub struct RecordingSource<'a> {
    rec: &'a Recording,
    interfaces: usize,
    frames: usize,
    events: usize,
}

impl<'a> RecordingSource<'a> {
    /// Plays `rec`.
    pub fn new(rec: &'a Recording) -> Self {
        RecordingSource {
            rec,
            interfaces: 0,
            frames: 0,
            events: 0,
        }
    }
}

impl Source for RecordingSource<'_> {
    fn next_event(&mut self) -> Result<Option<SourceEvent>> {
        if let Some(name) = self.rec.interfaces.get(self.interfaces) {
            let iface = u16::try_from(self.interfaces).unwrap_or(u16::MAX);
            self.interfaces += 1;
            return Ok(Some(SourceEvent::Interface {
                iface,
                name: name.clone(),
            }));
        }
        let frame = self.rec.frames.get(self.frames);
        if let Some(e) = self.rec.events.get(self.events)
            && frame.is_none_or(|f| e.t_ns < f.t_ns)
        {
            self.events += 1;
            let EventKind::Drop { dropped, total } = e.kind;
            return Ok(Some(SourceEvent::Drop {
                t_ns: e.t_ns,
                iface: e.iface,
                dropped,
                total,
            }));
        }
        let Some(frame) = frame else {
            return Ok(None);
        };
        self.frames += 1;
        Ok(Some(SourceEvent::Frame(*frame)))
    }

    /// Frames played so far.
    fn position(&self) -> u64 {
        self.frames as u64
    }
}

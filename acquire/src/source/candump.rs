//! [`CandumpSource`]: frames from a `candump -l` log file or standard input.

use std::fs::File;
use std::io::{self, BufRead, BufReader};

use super::{Source, SourceEvent};
use crate::candump::{Line, parse_line};
use crate::{Error, Result};

/// Reads a candump log line by line (one reused buffer, no per-line allocation).
///
/// Frames come in file order; interface indices are assigned in order of first
/// appearance. A malformed line is an error naming its line number, or with
/// `skip_bad` a [`SourceEvent::BadLine`]. Empty lines are ignored.
pub struct CandumpSource<R> {
    reader: R,
    buf: Vec<u8>,
    line_no: u64,
    skip_bad: bool,
    interfaces: Vec<String>,
    pending: Option<SourceEvent>,
    last_t_ns: u64,
    bytes_read: u64,
    done: bool,
}

impl CandumpSource<Box<dyn BufRead>> {
    /// Opens `path`, or standard input for `-`.
    pub fn open(path: &str, skip_bad: bool) -> Result<Self> {
        let reader: Box<dyn BufRead> = if path == "-" {
            Box::new(BufReader::with_capacity(1 << 16, io::stdin()))
        } else {
            let f = File::open(path)
                .map_err(|e| io::Error::new(e.kind(), format!("opening {path}: {e}")))?;
            Box::new(BufReader::with_capacity(1 << 16, f))
        };
        Ok(CandumpSource::new(reader, skip_bad))
    }
}

impl<R: BufRead> CandumpSource<R> {
    /// A source over any buffered reader.
    pub fn new(reader: R, skip_bad: bool) -> Self {
        CandumpSource {
            reader,
            buf: Vec::with_capacity(256),
            line_no: 0,
            skip_bad,
            interfaces: Vec::new(),
            pending: None,
            last_t_ns: 0,
            bytes_read: 0,
            done: false,
        }
    }

    /// Bytes consumed so far (for progress).
    pub fn bytes_read(&self) -> u64 {
        self.bytes_read
    }

    /// Interfaces seen so far, by index.
    pub fn interfaces(&self) -> &[String] {
        &self.interfaces
    }

    /// Index of `name`, and whether it is new.
    fn iface(&mut self, name: &str) -> Result<(u16, bool)> {
        if let Some(i) = self.interfaces.iter().position(|n| n == name) {
            return Ok((i as u16, false));
        }
        let i = u16::try_from(self.interfaces.len()).map_err(|_| Error::Candump {
            line: self.line_no,
            reason: "more than 65535 interfaces".into(),
        })?;
        self.interfaces.push(name.to_owned());
        Ok((i, true))
    }
}

impl<R: BufRead> CandumpSource<R> {
    fn event(&mut self, line: &[u8]) -> Result<SourceEvent> {
        let (name, what) = match parse_line(line) {
            Ok(Line::Frame { iface, frame, .. }) => (iface, Ok(frame)),
            Ok(Line::DropCount {
                dropped,
                iface,
                total,
            }) => (iface, Err((dropped, total))),
            Err(e) if self.skip_bad => {
                return Ok(SourceEvent::BadLine {
                    line: self.line_no,
                    reason: e.to_string(),
                });
            }
            Err(e) => {
                return Err(Error::Candump {
                    line: self.line_no,
                    reason: e.to_string(),
                });
            }
        };
        let (iface, new) = self.iface(name)?;
        let event = match what {
            Ok(mut frame) => {
                frame.iface = iface;
                self.last_t_ns = frame.t_ns;
                SourceEvent::Frame(frame)
            }
            Err((dropped, total)) => SourceEvent::Drop {
                t_ns: self.last_t_ns,
                iface,
                dropped,
                total,
            },
        };
        if new {
            self.pending = Some(event);
            return Ok(SourceEvent::Interface {
                iface,
                name: name.to_owned(),
            });
        }
        Ok(event)
    }
}

impl<R: BufRead> Source for CandumpSource<R> {
    fn next_event(&mut self) -> Result<Option<SourceEvent>> {
        if let Some(e) = self.pending.take() {
            return Ok(Some(e));
        }
        loop {
            if self.done {
                return Ok(None);
            }
            self.buf.clear();
            let n = self.reader.read_until(b'\n', &mut self.buf).map_err(|e| {
                io::Error::new(
                    e.kind(),
                    format!("reading candump line {}: {e}", self.line_no + 1),
                )
            })?;
            if n == 0 {
                self.done = true;
                return Ok(None);
            }
            self.bytes_read += n as u64;
            self.line_no += 1;
            if self.buf.last() == Some(&b'\n') {
                self.buf.pop();
            }
            if self.buf.is_empty() {
                continue;
            }
            let line = std::mem::take(&mut self.buf);
            let event = self.event(&line);
            self.buf = line;
            return event.map(Some);
        }
    }

    fn position(&self) -> u64 {
        self.bytes_read
    }
}

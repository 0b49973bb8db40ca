//! [`CandumpSource`]: frames from a `candump -l` log file or standard input.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{self, BufRead, BufReader};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, sync_channel};
use std::time::Duration;

use crate::{Error, Result};
use hydrobench_can::candump::{Line, parse_line};
use hydrobench_can::source::{Source, SourceEvent};

/// How long a piped input may stay quiet before the source reports [`SourceEvent::Idle`].
const IDLE_AFTER: Duration = Duration::from_millis(100);

/// Reads a candump log line by line (one reused buffer, no per-line allocation).
///
/// Frames come in file order; interface indices are assigned in order of first
/// appearance. A malformed line is an error naming its line number, or with
/// `skip_bad` a [`SourceEvent::BadLine`]. Empty lines are ignored.
///
/// Standard input is read by a thread, so that a quiet pipe (a bench idling between
/// lifts) yields [`SourceEvent::Idle`] every 100 ms: the sink then closes its chunk on
/// time and a stop request is seen, instead of both waiting for the next line.
pub struct CandumpSource<R> {
    reader: R,
    piped: Option<Piped>,
    buf: Vec<u8>,
    state: State,
    bytes_read: u64,
    done: bool,
}

/// What the line parser keeps between lines (apart from the reader, so that a line can
/// be parsed where it lies in the reader's buffer).
struct State {
    line_no: u64,
    skip_bad: bool,
    interfaces: Vec<String>,
    pending: Option<SourceEvent>,
    last_t_ns: u64,
}

impl CandumpSource<Box<dyn BufRead>> {
    /// Opens `path`, or standard input for `-`.
    pub fn open(path: &str, skip_bad: bool) -> Result<Self> {
        if path == "-" {
            let mut source =
                CandumpSource::new(Box::new(io::empty()) as Box<dyn BufRead>, skip_bad);
            source.piped = Some(Piped::spawn(BufReader::with_capacity(1 << 16, io::stdin())));
            return Ok(source);
        }
        let f = File::open(path).map_err(|e| Error::file(format!("opening {path}"), e))?;
        Ok(CandumpSource::new(
            Box::new(BufReader::with_capacity(1 << 16, f)),
            skip_bad,
        ))
    }
}

/// Lines of a blocking reader, read on their own thread and handed over in batches.
struct Piped {
    rx: Receiver<io::Result<Vec<Vec<u8>>>>,
    batch: VecDeque<Vec<u8>>,
}

impl Piped {
    fn spawn<R: io::Read + Send + 'static>(reader: BufReader<R>) -> Piped {
        let (tx, rx) = sync_channel(16);
        std::thread::spawn(move || read_batches(reader, &tx));
        Piped {
            rx,
            batch: VecDeque::new(),
        }
    }

    /// The next line (with its newline), `Ok(None)` at the end, `Err(None)` when
    /// nothing arrived for [`IDLE_AFTER`].
    fn next_line(&mut self) -> std::result::Result<Option<Vec<u8>>, Option<io::Error>> {
        loop {
            if let Some(line) = self.batch.pop_front() {
                return Ok(Some(line));
            }
            match self.rx.recv_timeout(IDLE_AFTER) {
                Ok(Ok(lines)) => self.batch.extend(lines),
                Ok(Err(e)) => return Err(Some(e)),
                Err(RecvTimeoutError::Timeout) => return Err(None),
                Err(RecvTimeoutError::Disconnected) => return Ok(None),
            }
        }
    }
}

/// Sends batches of lines: up to 512, and whatever is buffered before a read that could
/// block, so that no line waits on this side of the channel while the pipe is quiet.
fn read_batches<R: io::Read>(mut reader: BufReader<R>, tx: &SyncSender<io::Result<Vec<Vec<u8>>>>) {
    let mut lines = Vec::new();
    loop {
        if !lines.is_empty()
            && (lines.len() >= 512 || reader.buffer().is_empty())
            && tx.send(Ok(std::mem::take(&mut lines))).is_err()
        {
            return;
        }
        let mut line = Vec::with_capacity(80);
        match reader.read_until(b'\n', &mut line) {
            Ok(0) => break,
            Ok(_) => lines.push(line),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => {
                let _ = tx.send(Ok(std::mem::take(&mut lines)));
                let _ = tx.send(Err(e));
                return;
            }
        }
    }
    if !lines.is_empty() {
        let _ = tx.send(Ok(lines));
    }
}

impl<R: BufRead> CandumpSource<R> {
    /// A source over any buffered reader.
    pub fn new(reader: R, skip_bad: bool) -> Self {
        CandumpSource {
            reader,
            piped: None,
            buf: Vec::with_capacity(256),
            state: State {
                line_no: 0,
                skip_bad,
                interfaces: Vec::new(),
                pending: None,
                last_t_ns: 0,
            },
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
        &self.state.interfaces
    }
}

impl State {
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

impl State {
    /// The error of reading the next line.
    fn reading(&self, e: io::Error) -> Error {
        Error::file(format!("reading candump line {}", self.line_no + 1), e)
    }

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

/// The index of the first `\n` in `bytes`, eight bytes at a time (the byte loop it replaces
/// was a quarter of reading a line). A word's bytes equal to `\n` become zero bytes in
/// `x`; `(x - 0x01..) & !x & 0x80..` sets the high bit of its lowest zero byte (bits of
/// higher bytes may be set by the borrow, the lowest is exact).
fn find_newline(bytes: &[u8]) -> Option<usize> {
    const ONES: u64 = 0x0101_0101_0101_0101;
    const HIGHS: u64 = 0x8080_8080_8080_8080;
    const NEWLINES: u64 = ONES * b'\n' as u64;
    let (words, rest) = bytes.as_chunks::<8>();
    for (k, w) in words.iter().enumerate() {
        let x = u64::from_le_bytes(*w) ^ NEWLINES;
        let found = x.wrapping_sub(ONES) & !x & HIGHS;
        if found != 0 {
            return Some(k * 8 + (found.trailing_zeros() / 8) as usize);
        }
    }
    rest.iter()
        .position(|&c| c == b'\n')
        .map(|i| words.len() * 8 + i)
}

impl<R: BufRead> Source for CandumpSource<R> {
    fn next_event(&mut self) -> Result<Option<SourceEvent>> {
        if let Some(e) = self.state.pending.take() {
            return Ok(Some(e));
        }
        loop {
            if self.done {
                return Ok(None);
            }
            if self.piped.is_none() {
                // A whole line in the reader's buffer is parsed where it lies; a line cut
                // by the buffer's end (and the last line without newline) is copied below.
                let avail = match self.reader.fill_buf() {
                    Ok(avail) => avail,
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                    Err(e) => return Err(self.state.reading(e)),
                };
                if avail.is_empty() {
                    self.done = true;
                    return Ok(None);
                }
                if let Some(n) = find_newline(avail) {
                    self.state.line_no += 1;
                    let event = (n > 0).then(|| self.state.event(&avail[..n]));
                    self.reader.consume(n + 1);
                    self.bytes_read += n as u64 + 1;
                    match event {
                        None => continue,
                        Some(event) => return event.map(Some),
                    }
                }
            }
            self.buf.clear();
            let read = match &mut self.piped {
                None => self.reader.read_until(b'\n', &mut self.buf),
                Some(piped) => match piped.next_line() {
                    Ok(Some(line)) => {
                        self.buf = line;
                        Ok(self.buf.len())
                    }
                    Ok(None) => Ok(0),
                    Err(None) => return Ok(Some(SourceEvent::Idle)),
                    Err(Some(e)) => Err(e),
                },
            };
            let n = read.map_err(|e| self.state.reading(e))?;
            if n == 0 {
                self.done = true;
                return Ok(None);
            }
            self.bytes_read += n as u64;
            self.state.line_no += 1;
            if self.buf.last() == Some(&b'\n') {
                self.buf.pop();
            }
            if self.buf.is_empty() {
                continue;
            }
            return self.state.event(&self.buf).map(Some);
        }
    }

    fn position(&self) -> u64 {
        self.bytes_read
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn events<R: BufRead>(mut source: CandumpSource<R>) -> Vec<(SourceEvent, u64)> {
        let mut out = Vec::new();
        while let Some(e) = source.next_event().expect("event") {
            out.push((e, source.position()));
        }
        out
    }

    #[test]
    fn find_newline_finds_the_first_at_every_position() {
        // every length up to three words and every position of the first newline, with
        // bytes that differ from '\n' by one bit (0x0B, 0x8A) and a later newline
        for len in 0..24 {
            for at in 0..=len {
                let mut b: Vec<u8> = (0..len).map(|i| [b'a', 0x0B, 0x8A, 0x00][i % 4]).collect();
                if at < len {
                    b[at] = b'\n';
                    if at + 1 < len {
                        b[len - 1] = b'\n';
                    }
                }
                let want = b.iter().position(|&c| c == b'\n');
                assert_eq!(find_newline(&b), want, "{b:?}");
            }
        }
    }

    #[test]
    fn lines_cut_by_the_read_buffer_are_parsed_whole() {
        // lines in the buffer are parsed in place, a line across its end is copied: with
        // a 7-byte buffer every line is cut, with 64 KiB none is; both must agree (and
        // the empty line, the DROPCOUNT line and the last line without newline count)
        let log = "(1700000000.000100) can0 101#8929170100\n\n\
                   (1700000000.000200) can1 18FEEE00#00001E2700000000\n\
                   DROPCOUNT: dropped 2 CAN frames on 'can0' socket (total drops 2)\n\
                   (1700000000.000300) can0 123#R";
        let small = events(CandumpSource::new(
            BufReader::with_capacity(7, log.as_bytes()),
            false,
        ));
        let large = events(CandumpSource::new(
            BufReader::with_capacity(1 << 16, log.as_bytes()),
            false,
        ));
        assert_eq!(small, large);
        // can0, frame, can1, frame, drop, frame
        assert_eq!(small.len(), 6, "{small:?}");
        assert_eq!(small.last().map(|e| e.1), Some(log.len() as u64));
        let bad = "(1700000000.000100) can0 101#89\n(1700000000.000200) can0 1X1#00\n";
        let mut source =
            CandumpSource::new(BufReader::with_capacity(1 << 16, bad.as_bytes()), false);
        let mut seen = 0;
        let err = loop {
            match source.next_event() {
                Ok(Some(_)) => seen += 1,
                Ok(None) => panic!("the bad line was accepted"),
                Err(e) => break e.to_string(),
            }
        };
        assert_eq!(seen, 2);
        assert!(err.starts_with("candump line 2, column "), "{err}");
    }
}

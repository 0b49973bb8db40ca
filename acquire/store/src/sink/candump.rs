//! [`CandumpSink`]: frames and drop reports as a `candump -l` log (replayable with
//! canplayer), in candump's own layout.

use std::io::Write;

use super::mcap::Sink;
use crate::Result;
use hydrobench_can::candump::{Line, export_format, write_frame, write_line};
use hydrobench_can::frame::Frame;

/// Lines are collected in a buffer and written when it holds this many bytes: one write
/// per 32 KiB instead of one per line.
const WRITE_FROM_BYTES: usize = 1 << 15;

/// Writes a `candump -l` log: a line per frame (interface names right-aligned to the
/// longest name announced so far, as candump does with several interfaces; 6 decimals, or
/// 9 when a timestamp has sub-µs digits), a `DROPCOUNT` line per drop report. Notices and
/// skipped lines have no candump line and are left out.
pub struct CandumpSink<W: Write> {
    out: W,
    buf: Vec<u8>,
    interfaces: Vec<String>,
    width: usize,
    frames: u64,
}

impl<W: Write> CandumpSink<W> {
    /// A log written to `out` (buffered here: `out` need not be).
    pub fn new(out: W) -> Self {
        CandumpSink {
            out,
            buf: Vec::with_capacity(2 * WRITE_FROM_BYTES),
            interfaces: Vec::new(),
            width: 0,
            frames: 0,
        }
    }

    /// Frames written so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Writes what is buffered, flushes `out` and returns it.
    pub fn finish(mut self) -> Result<W> {
        self.out.write_all(&self.buf)?;
        self.buf.clear();
        self.out.flush()?;
        Ok(self.out)
    }

    fn write_due(&mut self) -> Result<()> {
        if self.buf.len() > WRITE_FROM_BYTES {
            self.out.write_all(&self.buf)?;
            self.buf.clear();
        }
        Ok(())
    }
}

/// The name of interface `iface` (`?` for one never announced).
fn name(interfaces: &[String], iface: u16) -> &str {
    interfaces
        .get(usize::from(iface))
        .map_or("?", String::as_str)
}

impl<W: Write> Sink for CandumpSink<W> {
    fn interface(&mut self, iface: u16, name: &str) -> Result<()> {
        let i = usize::from(iface);
        if self.interfaces.len() <= i {
            self.interfaces.resize(i + 1, String::new());
        }
        self.interfaces[i] = name.to_owned();
        self.width = self.width.max(name.len());
        Ok(())
    }

    fn frame(&mut self, frame: &Frame) -> Result<()> {
        let iface = name(&self.interfaces, frame.iface);
        let format = export_format(frame.t_ns, iface, self.width);
        write_frame(&mut self.buf, iface, frame, format);
        self.frames += 1;
        self.write_due()
    }

    fn drop_report(&mut self, _t_ns: u64, iface: u16, dropped: u32, total: u32) -> Result<()> {
        let line = Line::DropCount {
            dropped,
            iface: name(&self.interfaces, iface),
            total,
        };
        write_line(&mut self.buf, &line);
        self.write_due()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_and_drops_are_written_as_candump_lines_aligned_to_the_longest_name() -> Result<()> {
        let mut sink = CandumpSink::new(Vec::new());
        sink.interface(0, "can0")?;
        sink.interface(1, "vcan1")?;
        sink.frame(&Frame::data(
            1_700_000_000_000_001_000,
            0,
            0x123,
            &[0x11, 0x22],
        ))?;
        sink.drop_report(1_700_000_000_000_001_000, 0, 3, 7)?;
        sink.frame(&Frame::data(1_700_000_000_000_002_500, 1, 0x1ABCDE00, &[]))?;
        assert_eq!(sink.frames(), 2);
        let text = String::from_utf8(sink.finish()?).map_err(|e| e.utf8_error());
        assert_eq!(
            text.as_deref(),
            Ok("(1700000000.000001)  can0 123#1122\n\
                DROPCOUNT: dropped 3 CAN frames on 'can0' socket (total drops 7)\n\
                (1700000000.000002500) vcan1 1ABCDE00#\n")
        );
        Ok(())
    }
}

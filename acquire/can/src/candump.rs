//! The `candump -l` log format (can-utils): parser and writer, byte-level, no I/O.
//!
//! One line per frame, `(<seconds>.<fraction>) <iface> <frame>`:
//!
//! | frame text                 | meaning                                          |
//! |----------------------------|--------------------------------------------------|
//! | `123#11223344`             | classic data, 11-bit id, 4 bytes                 |
//! | `1ABCDE00#`                | classic data, 29-bit id (8 hex digits), no bytes |
//! | `123#R`, `123#R5`          | remote request (optionally with its length)      |
//! | `123#1122334455667788_C`   | classic 8 bytes with raw DLC 12 (`len8_dlc`)     |
//! | `123##5AABB`               | CAN FD, flags nibble (1 = BRS, 2 = ESI, 4 = FDF) |
//! | `20000040#0000000000000000`| error frame (`CAN_ERR_FLAG`), class bits in id   |
//!
//! plus `DROPCOUNT: dropped N CAN frame(s) on 'can0' socket (total drops M)` lines
//! written when the kernel dropped frames. The fraction has 6 (µs) or 9 (ns) digits.
//!
//! The parser accepts what candump writes (uppercase hex); [`write_line`] writes an
//! accepted line back byte-identically: `write_line(parse_line(l)) == l`.

use std::fmt;

use crate::frame::{Frame, FrameKind};

/// Linux `CAN_ERR_FLAG` as it appears in a candump id.
const CAN_ERR_FLAG: u32 = 0x2000_0000;

/// How a frame line was laid out, so it can be written back unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LineFormat {
    /// Digits of the seconds (candump pads to 10 with zeros).
    pub sec_width: u8,
    /// Digits of the fraction: 6 (µs) or 9 (ns).
    pub decimals: u8,
    /// Extra spaces before the interface name (candump right-aligns names).
    pub iface_pad: u8,
}

impl Default for LineFormat {
    /// What `candump -l` writes: `(%010lld.%06ld) %s`.
    fn default() -> Self {
        LineFormat {
            sec_width: 10,
            decimals: 6,
            iface_pad: 0,
        }
    }
}

/// One parsed log line. `frame.iface` is 0: the caller maps `iface` names to indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Line<'a> {
    /// A frame with its timestamp.
    Frame {
        /// Interface name as written.
        iface: &'a str,
        /// The frame (`t_ns` set from the timestamp).
        frame: Frame,
        /// Layout of the line.
        format: LineFormat,
    },
    /// The kernel dropped frames on `iface` since the previous report.
    DropCount {
        /// Frames dropped since the last DROPCOUNT line.
        dropped: u32,
        /// Interface name.
        iface: &'a str,
        /// Total drops on this socket so far.
        total: u32,
    },
}

/// Why a line was rejected: the 1-based column and what was expected there.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LineError {
    /// 1-based byte column where parsing failed.
    pub column: usize,
    /// What was expected vs found.
    pub reason: String,
}

impl fmt::Display for LineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "column {}: {}", self.column, self.reason)
    }
}

fn err(column: usize, reason: impl Into<String>) -> LineError {
    LineError {
        column: column + 1,
        reason: reason.into(),
    }
}

fn hex_val(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

fn found(c: Option<&u8>) -> String {
    match c {
        Some(c) if c.is_ascii_graphic() => format!("'{}'", *c as char),
        Some(c) => format!("byte 0x{c:02X}"),
        None => "end of line".to_owned(),
    }
}

const DROP_PREFIX: &[u8] = b"DROPCOUNT: dropped ";

/// Parses one line (without its trailing newline).
pub fn parse_line(line: &[u8]) -> Result<Line<'_>, LineError> {
    if line.starts_with(DROP_PREFIX) {
        return parse_dropcount(line);
    }
    let mut pos = 0;
    if line.first() != Some(&b'(') {
        return Err(err(
            0,
            format!("expected '(' or DROPCOUNT, found {}", found(line.first())),
        ));
    }
    pos += 1;
    let sec_start = pos;
    let mut sec: u64 = 0;
    while let Some(&c) = line.get(pos).filter(|c| c.is_ascii_digit()) {
        sec = sec
            .checked_mul(10)
            .and_then(|s| s.checked_add(u64::from(c - b'0')))
            .ok_or_else(|| err(pos, "seconds overflow"))?;
        pos += 1;
    }
    let sec_width = pos - sec_start;
    if sec_width == 0 || sec_width > 20 {
        return Err(err(
            pos,
            format!("expected seconds digits, found {}", found(line.get(pos))),
        ));
    }
    if line.get(pos) != Some(&b'.') {
        return Err(err(
            pos,
            format!("expected '.', found {}", found(line.get(pos))),
        ));
    }
    pos += 1;
    let frac_start = pos;
    let mut frac: u64 = 0;
    while let Some(&c) = line.get(pos).filter(|c| c.is_ascii_digit()) {
        frac = frac.saturating_mul(10).saturating_add(u64::from(c - b'0'));
        pos += 1;
    }
    let decimals = pos - frac_start;
    let frac_ns = match decimals {
        6 => frac * 1_000,
        9 => frac,
        n => {
            return Err(err(
                frac_start,
                format!("expected 6 or 9 decimals, found {n}"),
            ));
        }
    };
    let t_ns = sec
        .checked_mul(1_000_000_000)
        .and_then(|s| s.checked_add(frac_ns))
        .ok_or_else(|| err(sec_start, "timestamp does not fit in u64 nanoseconds"))?;
    if line.get(pos) != Some(&b')') {
        return Err(err(
            pos,
            format!("expected ')', found {}", found(line.get(pos))),
        ));
    }
    pos += 1;
    if line.get(pos) != Some(&b' ') {
        return Err(err(
            pos,
            format!("expected ' ', found {}", found(line.get(pos))),
        ));
    }
    pos += 1;
    let pad_start = pos;
    while line.get(pos) == Some(&b' ') {
        pos += 1;
    }
    let iface_pad = pos - pad_start;
    let iface_start = pos;
    while line.get(pos).is_some_and(|c| c.is_ascii_graphic()) {
        pos += 1;
    }
    if pos == iface_start {
        return Err(err(
            pos,
            format!("expected an interface name, found {}", found(line.get(pos))),
        ));
    }
    let iface = std::str::from_utf8(&line[iface_start..pos])
        .map_err(|_| err(iface_start, "interface name is not ASCII"))?;
    if iface_pad > 255 || iface.len() > 15 {
        return Err(err(
            iface_start,
            "interface name longer than 15 characters (IFNAMSIZ)",
        ));
    }
    if line.get(pos) != Some(&b' ') {
        return Err(err(
            pos,
            format!("expected ' ', found {}", found(line.get(pos))),
        ));
    }
    pos += 1;
    let mut frame = parse_frame(line, pos)?;
    frame.t_ns = t_ns;
    Ok(Line::Frame {
        iface,
        frame,
        format: LineFormat {
            sec_width: sec_width as u8,
            decimals: decimals as u8,
            iface_pad: iface_pad as u8,
        },
    })
}

fn parse_frame(line: &[u8], start: usize) -> Result<Frame, LineError> {
    let mut pos = start;
    let mut id: u32 = 0;
    while let Some(v) = line.get(pos).and_then(|&c| hex_val(c)) {
        if pos - start >= 8 {
            return Err(err(pos, "CAN id longer than 8 hex digits"));
        }
        id = id << 4 | u32::from(v);
        pos += 1;
    }
    let digits = pos - start;
    if line.get(pos) != Some(&b'#') {
        return Err(err(
            pos,
            format!(
                "expected uppercase hex id digits then '#', found {}",
                found(line.get(pos))
            ),
        ));
    }
    let mut frame = Frame::data(0, 0, 0, &[]);
    match digits {
        3 => {
            if id > 0x7FF {
                return Err(err(start, format!("11-bit id 0x{id:03X} exceeds 0x7FF")));
            }
            frame.extended = false;
        }
        8 => {
            if id & CAN_ERR_FLAG != 0 && id > 0x3FFF_FFFF {
                // the EFF/RTR flag bits would be lost on the way back out
                return Err(err(
                    start,
                    format!("error frame id 0x{id:08X} has flag bits above 0x3FFFFFFF"),
                ));
            } else if id & CAN_ERR_FLAG != 0 {
                frame.kind = FrameKind::Error;
                frame.extended = false;
                id &= 0x1FFF_FFFF;
            } else if id > 0x1FFF_FFFF {
                return Err(err(
                    start,
                    format!("29-bit id 0x{id:08X} exceeds 0x1FFFFFFF"),
                ));
            } else {
                frame.extended = true;
            }
        }
        n => {
            return Err(err(
                start,
                format!("expected 3 or 8 hex id digits, found {n}"),
            ));
        }
    }
    frame.id = id;
    pos += 1;
    let mut max_len = 8;
    match line.get(pos) {
        Some(b'#') if frame.kind != FrameKind::Error => {
            pos += 1;
            let Some(flags) = line.get(pos).and_then(|&c| hex_val(c)) else {
                return Err(err(
                    pos,
                    format!(
                        "expected CAN FD flags nibble, found {}",
                        found(line.get(pos))
                    ),
                ));
            };
            if flags > 7 {
                return Err(err(
                    pos,
                    format!(
                        "CAN FD flags 0x{flags:X} has unknown bits (known: 1 BRS, 2 ESI, 4 FDF)"
                    ),
                ));
            }
            frame.kind = FrameKind::Fd {
                brs: flags & 1 != 0,
                esi: flags & 2 != 0,
                fdf: flags & 4 != 0,
            };
            pos += 1;
            max_len = 64;
        }
        Some(b'R') if frame.kind == FrameKind::Data => {
            frame.kind = FrameKind::Remote;
            pos += 1;
            if let Some(&c) = line.get(pos) {
                match c {
                    b'1'..=b'8' => frame.len = c - b'0',
                    _ => {
                        return Err(err(
                            pos,
                            format!("expected remote length 1..8, found {}", found(Some(&c))),
                        ));
                    }
                }
                pos += 1;
                if frame.len == 8 && line.get(pos) == Some(&b'_') {
                    pos += 1;
                    frame.raw_dlc = parse_raw_dlc(line, pos)?;
                    pos += 1;
                }
            }
            return end(line, pos, frame);
        }
        _ => {}
    }
    let mut n = 0usize;
    while let Some(hi) = line.get(pos).and_then(|&c| hex_val(c)) {
        let Some(lo) = line.get(pos + 1).and_then(|&c| hex_val(c)) else {
            return Err(err(
                pos + 1,
                format!(
                    "expected second hex digit of byte {n}, found {}",
                    found(line.get(pos + 1))
                ),
            ));
        };
        if n >= max_len {
            return Err(err(pos, format!("more than {max_len} data bytes")));
        }
        frame.data[n] = hi << 4 | lo;
        n += 1;
        pos += 2;
    }
    frame.len = n as u8;
    if frame.kind == FrameKind::Data && n == 8 && line.get(pos) == Some(&b'_') {
        pos += 1;
        frame.raw_dlc = parse_raw_dlc(line, pos)?;
        pos += 1;
    }
    end(line, pos, frame)
}

fn parse_raw_dlc(line: &[u8], pos: usize) -> Result<u8, LineError> {
    match line.get(pos).and_then(|&c| hex_val(c)) {
        Some(d @ 9..=15) => Ok(d),
        _ => Err(err(
            pos,
            format!(
                "expected raw DLC 9..F after '_', found {}",
                found(line.get(pos))
            ),
        )),
    }
}

fn end(line: &[u8], pos: usize, frame: Frame) -> Result<Frame, LineError> {
    if pos == line.len() {
        Ok(frame)
    } else {
        Err(err(
            pos,
            format!("expected end of line, found {}", found(line.get(pos))),
        ))
    }
}

fn parse_dropcount(line: &[u8]) -> Result<Line<'_>, LineError> {
    // DROPCOUNT: dropped %u CAN frame%s on '%s' socket (total drops %u)
    let mut pos = DROP_PREFIX.len();
    let dropped = parse_u32(line, &mut pos)?;
    let word: &[u8] = if dropped == 1 {
        b" CAN frame on '"
    } else {
        b" CAN frames on '"
    };
    expect(line, &mut pos, word)?;
    let iface_start = pos;
    while line
        .get(pos)
        .is_some_and(|&c| c != b'\'' && c.is_ascii_graphic())
    {
        pos += 1;
    }
    let iface = std::str::from_utf8(&line[iface_start..pos])
        .map_err(|_| err(iface_start, "interface name is not ASCII"))?;
    if iface.is_empty() {
        return Err(err(pos, "expected an interface name"));
    }
    expect(line, &mut pos, b"' socket (total drops ")?;
    let total = parse_u32(line, &mut pos)?;
    expect(line, &mut pos, b")")?;
    if pos != line.len() {
        return Err(err(
            pos,
            format!("expected end of line, found {}", found(line.get(pos))),
        ));
    }
    Ok(Line::DropCount {
        dropped,
        iface,
        total,
    })
}

fn expect(line: &[u8], pos: &mut usize, text: &[u8]) -> Result<(), LineError> {
    if line.get(*pos..*pos + text.len()) == Some(text) {
        *pos += text.len();
        Ok(())
    } else {
        Err(err(
            *pos,
            format!("expected \"{}\"", String::from_utf8_lossy(text)),
        ))
    }
}

fn parse_u32(line: &[u8], pos: &mut usize) -> Result<u32, LineError> {
    let start = *pos;
    let mut v: u32 = 0;
    while let Some(&c) = line.get(*pos).filter(|c| c.is_ascii_digit()) {
        v = v
            .checked_mul(10)
            .and_then(|v| v.checked_add(u32::from(c - b'0')))
            .ok_or_else(|| err(start, "number does not fit in u32"))?;
        *pos += 1;
    }
    if *pos == start || (line[start] == b'0' && *pos - start > 1) {
        return Err(err(
            start,
            format!(
                "expected a decimal number, found {}",
                found(line.get(start))
            ),
        ));
    }
    Ok(v)
}

const HEX: &[u8; 16] = b"0123456789ABCDEF";

/// Appends one line (with `\n`) for `line` to `out`. Inverse of [`parse_line`].
pub fn write_line(out: &mut Vec<u8>, line: &Line<'_>) {
    match *line {
        Line::Frame {
            iface,
            frame,
            format,
        } => write_frame(out, iface, &frame, format),
        Line::DropCount {
            dropped,
            iface,
            total,
        } => {
            let s = if dropped == 1 { "" } else { "s" };
            out.extend_from_slice(
                format!("DROPCOUNT: dropped {dropped} CAN frame{s} on '{iface}' socket (total drops {total})\n")
                    .as_bytes(),
            );
        }
    }
}

fn push_dec(out: &mut Vec<u8>, mut v: u64, width: usize) {
    let mut buf = [b'0'; 20];
    let mut i = buf.len();
    while v > 0 {
        i -= 1;
        buf[i] = b'0' + (v % 10) as u8;
        v /= 10;
    }
    let digits = (buf.len() - i).max(width.min(20));
    out.extend_from_slice(&buf[buf.len() - digits..]);
}

fn push_hex(out: &mut Vec<u8>, v: u32, digits: u32) {
    for k in (0..digits).rev() {
        out.push(HEX[(v >> (4 * k) & 0xF) as usize]);
    }
}

/// Appends the candump line of `frame` (timestamp from `frame.t_ns`) to `out`.
pub fn write_frame(out: &mut Vec<u8>, iface: &str, frame: &Frame, format: LineFormat) {
    out.push(b'(');
    push_dec(
        out,
        frame.t_ns / 1_000_000_000,
        usize::from(format.sec_width),
    );
    out.push(b'.');
    let ns = frame.t_ns % 1_000_000_000;
    if format.decimals == 9 {
        push_dec(out, ns, 9);
    } else {
        push_dec(out, ns / 1_000, 6);
    }
    out.extend_from_slice(b") ");
    out.resize(out.len() + usize::from(format.iface_pad), b' ');
    out.extend_from_slice(iface.as_bytes());
    out.push(b' ');
    match frame.kind {
        FrameKind::Error => push_hex(out, frame.id | CAN_ERR_FLAG, 8),
        _ if frame.extended => push_hex(out, frame.id, 8),
        _ => push_hex(out, frame.id, 3),
    }
    out.push(b'#');
    if let FrameKind::Remote = frame.kind {
        out.push(b'R');
        if frame.len > 0 {
            out.push(HEX[usize::from(frame.len & 0xF)]);
            if frame.raw_dlc > 8 {
                out.push(b'_');
                out.push(HEX[usize::from(frame.raw_dlc & 0xF)]);
            }
        }
        out.push(b'\n');
        return;
    }
    if let FrameKind::Fd { brs, esi, fdf } = frame.kind {
        out.push(b'#');
        out.push(HEX[usize::from(brs) | usize::from(esi) << 1 | usize::from(fdf) << 2]);
    }
    for &b in frame.payload() {
        out.push(HEX[usize::from(b >> 4)]);
        out.push(HEX[usize::from(b & 0xF)]);
    }
    if matches!(frame.kind, FrameKind::Data) && frame.len == 8 && frame.raw_dlc > 8 {
        out.push(b'_');
        out.push(HEX[usize::from(frame.raw_dlc & 0xF)]);
    }
    out.push(b'\n');
}

/// The layout [`write_frame`] should use for a frame when exporting: candump's own
/// (10-digit seconds, 6 decimals), 9 decimals when the timestamp has sub-µs digits,
/// interface names right-aligned to `width` as candump does with several interfaces.
pub fn export_format(t_ns: u64, iface: &str, width: usize) -> LineFormat {
    LineFormat {
        sec_width: 10,
        decimals: if t_ns.is_multiple_of(1_000) { 6 } else { 9 },
        iface_pad: width.saturating_sub(iface.len()).min(255) as u8,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip(text: &str) -> Line<'_> {
        let line = parse_line(text.as_bytes()).expect("line parses");
        let mut out = Vec::new();
        write_line(&mut out, &line);
        assert_eq!(String::from_utf8_lossy(&out), format!("{text}\n"));
        line
    }

    #[test]
    fn classic_frame_is_parsed_and_written_back() {
        let Line::Frame {
            iface,
            frame,
            format,
        } = roundtrip("(1436509052.249713) vcan0 123#11223344")
        else {
            panic!("not a frame");
        };
        assert_eq!(iface, "vcan0");
        // 1436509052 s * 1e9 + 249713 µs * 1e3
        assert_eq!(frame.t_ns, 1_436_509_052_249_713_000);
        assert_eq!((frame.id, frame.extended, frame.len), (0x123, false, 4));
        assert_eq!(frame.payload(), &[0x11, 0x22, 0x33, 0x44]);
        assert_eq!(format.decimals, 6);
    }

    #[test]
    fn every_line_kind_round_trips() {
        for text in [
            "(1436509052.249713) can0 1ABCDE00#",
            "(1436509052.249713) can0 123#R",
            "(1436509052.249713) can0 123#R5",
            "(1436509052.249713) can0 123#R8_C",
            "(1436509052.249713) can0 123#1122334455667788_9",
            "(1436509052.249713) can0 123##5AABB",
            "(1436509052.249713) can0 12345678##0",
            "(1436509052.249713123)  can1 20000040#0000000000000000",
            "(0000000001.000001) can0 7FF#00",
            "DROPCOUNT: dropped 1 CAN frame on 'can0' socket (total drops 1)",
            "DROPCOUNT: dropped 12 CAN frames on 'can1' socket (total drops 40)",
        ] {
            roundtrip(text);
        }
    }

    #[test]
    fn fd_flags_and_error_class_are_decoded() {
        let Line::Frame { frame, .. } = roundtrip("(1.000000) can0 123##3AABB") else {
            panic!("not a frame");
        };
        assert_eq!(
            frame.kind,
            FrameKind::Fd {
                brs: true,
                esi: true,
                fdf: false
            }
        );
        let Line::Frame { frame, format, .. } =
            roundtrip("(1.000000001) can0 20000040#0000000000000000")
        else {
            panic!("not a frame");
        };
        assert!(frame.is_bus_off());
        assert_eq!(frame.t_ns, 1_000_000_001);
        assert_eq!(format.decimals, 9);
    }

    #[test]
    fn malformed_lines_name_the_column() {
        for (text, column) in [
            ("1436509052.249713) can0 123#00", 1),
            ("(1436509052.2497) can0 123#00", 13),
            ("(1.000000) can0 1234#00", 17),
            ("(1.000000) can0 123#0", 22),
            ("(1.000000) can0 123#001122334455667788", 37),
            ("(1.000000) can0 800#00", 17),
            ("(1.000000) can0 123#aa", 21),
            ("(1.000000) can0 123#00 trailing", 23),
            ("DROPCOUNT: dropped x", 20),
        ] {
            let e = parse_line(text.as_bytes()).expect_err(text);
            assert_eq!(e.column, column, "{text}: {e}");
        }
    }
}

//! The DBC file as text: its encoding (UTF-8 or Windows-1252) and the `BO_` ids as
//! written, checked before the parser sees them.

use crate::{Error, Result};

/// How the bytes of a DBC file are read as text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DbcEncoding {
    /// UTF-8 when the bytes are valid UTF-8, else Windows-1252.
    #[default]
    Auto,
    /// UTF-8 (a byte order mark is skipped).
    Utf8,
    /// Windows-1252 (Vector CANdb++'s encoding).
    Cp1252,
}

impl std::str::FromStr for DbcEncoding {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "auto" => Ok(DbcEncoding::Auto),
            "utf-8" | "utf8" => Ok(DbcEncoding::Utf8),
            "cp1252" | "windows-1252" => Ok(DbcEncoding::Cp1252),
            _ => Err(format!(
                "unknown DBC encoding \"{s}\" (expected auto, utf-8 or cp1252)"
            )),
        }
    }
}

/// Windows-1252's characters for bytes 0x80..=0x9F (`None`: undefined); the other bytes
/// are their Latin-1 code points.
const CP1252_HIGH: [Option<char>; 32] = [
    Some('€'),
    None,
    Some('‚'),
    Some('ƒ'),
    Some('„'),
    Some('…'),
    Some('†'),
    Some('‡'),
    Some('ˆ'),
    Some('‰'),
    Some('Š'),
    Some('‹'),
    Some('Œ'),
    None,
    Some('Ž'),
    None,
    None,
    Some('‘'),
    Some('’'),
    Some('“'),
    Some('”'),
    Some('•'),
    Some('–'),
    Some('—'),
    Some('˜'),
    Some('™'),
    Some('š'),
    Some('›'),
    Some('œ'),
    None,
    Some('ž'),
    Some('Ÿ'),
];

/// The text of a DBC file: UTF-8, or Windows-1252 (detected when the bytes are not valid
/// UTF-8, or chosen). An invalid byte (one Windows-1252 leaves undefined, a NUL) is an
/// error naming its line.
pub fn dbc_text(bytes: &[u8], encoding: DbcEncoding) -> Result<String> {
    let line_of = |at: usize| bytes[..at].iter().filter(|b| **b == b'\n').count() + 1;
    if let Some(at) = bytes.iter().position(|b| *b == 0) {
        return Err(Error::Dbc(format!(
            "line {}: byte 0x00 (NUL): not a text file",
            line_of(at)
        )));
    }
    let utf8 = || {
        let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
        std::str::from_utf8(bytes).map(str::to_owned)
    };
    match encoding {
        DbcEncoding::Utf8 => utf8().map_err(|e| {
            Error::Dbc(format!(
                "line {}: byte 0x{:02X} is not UTF-8 (try --dbc-encoding cp1252)",
                line_of(e.valid_up_to()),
                bytes[e.valid_up_to()]
            ))
        }),
        DbcEncoding::Auto if let Ok(text) = utf8() => Ok(text),
        DbcEncoding::Auto | DbcEncoding::Cp1252 => {
            let mut text = String::with_capacity(bytes.len() + bytes.len() / 8);
            for (at, &b) in bytes.iter().enumerate() {
                let c = match b {
                    0x80..=0x9F => CP1252_HIGH[usize::from(b - 0x80)].ok_or_else(|| {
                        Error::Dbc(format!(
                            "line {}: byte 0x{b:02X} is neither UTF-8 nor Windows-1252",
                            line_of(at)
                        ))
                    })?,
                    _ => char::from(b),
                };
                text.push(c);
            }
            Ok(text)
        }
    }
}

/// `BO_` lines as written: (1-based line, id as written, name). can-dbc stores a
/// standard id in 16 bits and masks an extended one, so the ids are checked here.
fn message_lines(text: &str) -> Vec<(usize, &str, &str)> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() != Some("BO_") {
            continue;
        }
        let (Some(id), Some(name)) = (words.next(), words.next()) else {
            continue;
        };
        out.push((n + 1, id, name.trim_end_matches(':')));
    }
    out
}

pub(super) const INDEPENDENT_SIGNALS: &str = "VECTOR__INDEPENDENT_SIG_MSG";

pub(super) fn check_ids(text: &str) -> Result<()> {
    for (line, id, name) in message_lines(text) {
        let Ok(raw) = id.parse::<u64>() else {
            continue; // the parser reports it
        };
        if name == INDEPENDENT_SIGNALS {
            continue;
        }
        if raw > u64::from(u32::MAX) {
            return Err(Error::Dbc(format!(
                "line {line}: BO_ {id} {name}: id above 32 bits"
            )));
        }
        if raw & 1 << 31 == 0 && raw > 0x7FF {
            return Err(Error::Dbc(format!(
                "line {line}: BO_ {id} {name}: standard id 0x{raw:X} above 0x7FF; a 29-bit id has bit 31 set (0x{:X} = {})",
                raw | 1 << 31,
                raw | 1 << 31
            )));
        }
        if raw & 1 << 31 != 0 && raw & 0x7FFF_FFFF > 0x1FFF_FFFF {
            return Err(Error::Dbc(format!(
                "line {line}: BO_ {id} {name}: extended id 0x{:X} above 29 bits",
                raw & 0x7FFF_FFFF
            )));
        }
    }
    Ok(())
}

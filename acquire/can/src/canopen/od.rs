//! Object dictionaries: entries addressed by (index, subindex), their CiA 301 data types
//! and values, and the CiA 303-2 encoding of physical units (CiA 404's object 0x6131).

use std::collections::BTreeMap;
use std::fmt;

/// A CiA 301 data type (7.4.7.1, table 44), by its index in the dictionary (0x0001..).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct DataType(pub u16);

impl DataType {
    /// BOOLEAN.
    pub const BOOLEAN: DataType = DataType(0x01);
    /// INTEGER8.
    pub const INTEGER8: DataType = DataType(0x02);
    /// INTEGER16.
    pub const INTEGER16: DataType = DataType(0x03);
    /// INTEGER32.
    pub const INTEGER32: DataType = DataType(0x04);
    /// UNSIGNED8.
    pub const UNSIGNED8: DataType = DataType(0x05);
    /// UNSIGNED16.
    pub const UNSIGNED16: DataType = DataType(0x06);
    /// UNSIGNED32.
    pub const UNSIGNED32: DataType = DataType(0x07);
    /// REAL32 (IEEE 754 single).
    pub const REAL32: DataType = DataType(0x08);
    /// VISIBLE_STRING.
    pub const VISIBLE_STRING: DataType = DataType(0x09);
    /// OCTET_STRING.
    pub const OCTET_STRING: DataType = DataType(0x0A);
    /// UNICODE_STRING (UTF-16LE).
    pub const UNICODE_STRING: DataType = DataType(0x0B);
    /// DOMAIN.
    pub const DOMAIN: DataType = DataType(0x0F);
    /// REAL64.
    pub const REAL64: DataType = DataType(0x11);

    /// The size in bits of a fixed-size numeric type; `None` for strings, domains and
    /// types this crate does not decode (TIME_OF_DAY, TIME_DIFFERENCE).
    pub fn bits(self) -> Option<u32> {
        Some(match self.0 {
            0x01 => 1,
            0x02 | 0x05 => 8,
            0x03 | 0x06 => 16,
            0x04 | 0x07 | 0x08 => 32,
            0x10 | 0x16 => 24,
            0x11 | 0x15 | 0x1B => 64,
            0x12 | 0x18 => 40,
            0x13 | 0x19 => 48,
            0x14 | 0x1A => 56,
            _ => return None,
        })
    }

    /// INTEGER8 .. INTEGER64.
    pub fn is_signed(self) -> bool {
        matches!(self.0, 0x02..=0x04 | 0x10 | 0x12..=0x15)
    }

    /// REAL32 or REAL64.
    pub fn is_float(self) -> bool {
        matches!(self.0, 0x08 | 0x11)
    }

    /// VISIBLE_STRING, OCTET_STRING, UNICODE_STRING or DOMAIN: a value of any length.
    pub fn is_variable(self) -> bool {
        matches!(self.0, 0x09..=0x0B | 0x0F)
    }

    /// CiA 301's name of the type (`UNSIGNED16`), or its index for others.
    pub fn name(self) -> String {
        let name = match self.0 {
            0x01 => "BOOLEAN",
            0x02 => "INTEGER8",
            0x03 => "INTEGER16",
            0x04 => "INTEGER32",
            0x05 => "UNSIGNED8",
            0x06 => "UNSIGNED16",
            0x07 => "UNSIGNED32",
            0x08 => "REAL32",
            0x09 => "VISIBLE_STRING",
            0x0A => "OCTET_STRING",
            0x0B => "UNICODE_STRING",
            0x0C => "TIME_OF_DAY",
            0x0D => "TIME_DIFFERENCE",
            0x0F => "DOMAIN",
            0x10 => "INTEGER24",
            0x11 => "REAL64",
            0x12 => "INTEGER40",
            0x13 => "INTEGER48",
            0x14 => "INTEGER56",
            0x15 => "INTEGER64",
            0x16 => "UNSIGNED24",
            0x18 => "UNSIGNED40",
            0x19 => "UNSIGNED48",
            0x1A => "UNSIGNED56",
            0x1B => "UNSIGNED64",
            _ => return format!("data type 0x{:04X}", self.0),
        };
        name.to_owned()
    }

    /// The value of this type in `bytes` (little-endian, as SDO and PDO carry it);
    /// `None` when the length does not fit the type.
    pub fn decode(self, bytes: &[u8]) -> Option<Value> {
        if self == DataType::VISIBLE_STRING {
            // CiA 301: a visible string may be shorter than the object and end in NULs.
            let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
            return Some(Value::Text(
                String::from_utf8_lossy(&bytes[..end]).into_owned(),
            ));
        }
        if self.is_variable() {
            return Some(Value::Bytes(bytes.to_vec()));
        }
        let bits = self.bits()?;
        let n = bits.div_ceil(8) as usize;
        if bytes.len() < n {
            return None;
        }
        let mut raw = 0u64;
        for (i, b) in bytes[..n].iter().enumerate() {
            raw |= u64::from(*b) << (8 * i);
        }
        Some(if self == DataType::REAL32 {
            Value::Real(f64::from(f32::from_bits(raw as u32)))
        } else if self == DataType::REAL64 {
            Value::Real(f64::from_bits(raw))
        } else if self.is_signed() {
            let shift = 64 - bits;
            Value::Int(((raw << shift) as i64) >> shift)
        } else {
            Value::UInt(raw)
        })
    }

    /// `value` as this type's little-endian bytes; `None` when it does not fit.
    pub fn encode(self, value: &Value) -> Option<Vec<u8>> {
        match value {
            Value::Text(s) if self == DataType::VISIBLE_STRING => Some(s.as_bytes().to_vec()),
            Value::Bytes(b) if self.is_variable() => Some(b.clone()),
            Value::Real(x) if self == DataType::REAL32 => {
                Some((*x as f32).to_bits().to_le_bytes().to_vec())
            }
            Value::Real(x) if self == DataType::REAL64 => Some(x.to_bits().to_le_bytes().to_vec()),
            Value::Int(_) | Value::UInt(_) if !self.is_float() => {
                let bits = self.bits()?;
                let raw = match *value {
                    Value::Int(i) if self.is_signed() => {
                        let lim = 1i128 << (bits - 1);
                        if !(-lim..lim).contains(&i128::from(i)) {
                            return None;
                        }
                        i as u64
                    }
                    Value::UInt(u) if self.is_signed() => {
                        if u128::from(u) >= 1u128 << (bits - 1) {
                            return None;
                        }
                        u
                    }
                    Value::Int(i) => u64::try_from(i).ok()?,
                    Value::UInt(u) => u,
                    _ => return None,
                };
                if !self.is_signed() && bits < 64 && raw >> bits != 0 {
                    return None;
                }
                let n = bits.div_ceil(8) as usize;
                Some(raw.to_le_bytes()[..n].to_vec())
            }
            _ => None,
        }
    }
}

/// A value in an object dictionary.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A signed integer.
    Int(i64),
    /// An unsigned integer (and BOOLEAN).
    UInt(u64),
    /// REAL32 or REAL64.
    Real(f64),
    /// VISIBLE_STRING.
    Text(String),
    /// OCTET_STRING, UNICODE_STRING, DOMAIN.
    Bytes(Vec<u8>),
}

impl Value {
    /// The value as an unsigned integer, if it is a non-negative integer.
    pub fn as_u64(&self) -> Option<u64> {
        match *self {
            Value::UInt(u) => Some(u),
            Value::Int(i) => u64::try_from(i).ok(),
            _ => None,
        }
    }

    /// The value as a number.
    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            Value::UInt(u) => Some(u as f64),
            Value::Int(i) => Some(i as f64),
            Value::Real(x) => Some(x),
            _ => None,
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Int(i) => write!(f, "{i}"),
            Value::UInt(u) => write!(f, "{u}"),
            Value::Real(x) => write!(f, "{x}"),
            Value::Text(s) => write!(f, "{s}"),
            Value::Bytes(b) => {
                for x in b {
                    write!(f, "{x:02X}")?;
                }
                Ok(())
            }
        }
    }
}

/// Who may read or write an entry (CiA 306 `AccessType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// `ro`: read only (may change, e.g. a process value).
    ReadOnly,
    /// `wo`.
    WriteOnly,
    /// `rw`, `rwr`, `rww`.
    ReadWrite,
    /// `const`.
    Const,
}

impl Access {
    /// The EDS keyword (`rwr`/`rww` read as `rw`).
    pub fn as_str(self) -> &'static str {
        match self {
            Access::ReadOnly => "ro",
            Access::WriteOnly => "wo",
            Access::ReadWrite => "rw",
            Access::Const => "const",
        }
    }

    /// The access an EDS keyword names (case-insensitive).
    pub fn from_keyword(s: &str) -> Option<Access> {
        Some(match s.trim().to_ascii_lowercase().as_str() {
            "ro" => Access::ReadOnly,
            "wo" => Access::WriteOnly,
            "rw" | "rwr" | "rww" => Access::ReadWrite,
            "const" => Access::Const,
            _ => return None,
        })
    }

    /// An SDO upload may read it.
    pub fn readable(self) -> bool {
        self != Access::WriteOnly
    }

    /// An SDO download may write it.
    pub fn writable(self) -> bool {
        matches!(self, Access::WriteOnly | Access::ReadWrite)
    }
}

/// One entry (a VAR, or a subindex of an ARRAY or RECORD).
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// `ParameterName`.
    pub name: String,
    /// Its data type.
    pub data_type: DataType,
    /// Its access.
    pub access: Access,
    /// Whether it may be mapped into a PDO.
    pub pdo_mappable: bool,
    /// Its value: the EDS `DefaultValue` (`$NODEID` resolved), or what a device holds.
    pub value: Option<Value>,
}

/// An object dictionary: entries by (index, subindex), with the name of each object.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObjectDictionary {
    /// The entries.
    pub entries: BTreeMap<(u16, u8), Entry>,
    /// `ParameterName` of each object (index), VAR or not.
    pub objects: BTreeMap<u16, String>,
}

impl ObjectDictionary {
    /// The entry at (index, subindex).
    pub fn get(&self, index: u16, sub: u8) -> Option<&Entry> {
        self.entries.get(&(index, sub))
    }

    /// The value at (index, subindex), if the entry has one.
    pub fn value(&self, index: u16, sub: u8) -> Option<&Value> {
        self.get(index, sub)?.value.as_ref()
    }

    /// Adds (or replaces) an entry; `object` names its object when it is new.
    pub fn insert(&mut self, index: u16, sub: u8, entry: Entry) {
        self.objects
            .entry(index)
            .or_insert_with(|| entry.name.clone());
        self.entries.insert((index, sub), entry);
    }
}

/// A physical unit in CiA 303-2's encoding (CiA 404's AI physical unit, 0x6131): bits
/// 31..24 the prefix (a power of ten, two's complement: 0x06 = mega, 0xFD = milli), bits
/// 23..16 the unit (0x22 = pascal), bits 15..0 reserved (0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhysicalUnit(pub u32);

impl PhysicalUnit {
    /// The unit as the DBC and stand.toml spell it (`MPa`, `bar`, `degC`, `deg`, `%`,
    /// `V`, `mA`); `None` for a unit or prefix this crate has no name for.
    pub fn text(self) -> Option<String> {
        let prefix = (self.0 >> 24) as u8 as i8;
        let unit = ((self.0 >> 16) & 0xFF) as u8;
        if self.0 & 0xFFFF != 0 {
            return None;
        }
        // CiA 303-2's SI base and derived units that a pressure, angle or temperature
        // transmitter reports. Its codes for units outside the SI (bar, degree) are not
        // here: a transmitter reporting one gets the unit stand.toml declares, with a
        // warning.
        let symbol = match unit {
            0x00 => "",
            0x01 => "m",
            0x03 => "s",
            0x04 => "A",
            0x05 => "K",
            0x10 => "rad",
            0x22 => "Pa",
            0x26 => "V",
            0x2D => "degC",
            _ => return None,
        };
        let p = match prefix {
            0 => "",
            3 => "k",
            6 => "M",
            9 => "G",
            2 => "h",
            -1 => "d",
            -2 => "c",
            -3 => "m",
            -6 => "u",
            _ => return None,
        };
        match (p, symbol) {
            // a dimensionless value with prefix -2 is a percentage
            ("c", "") => Some("%".to_owned()),
            (_, "") if p.is_empty() => Some(String::new()),
            (_, "") => None,
            ("", s) => Some(s.to_owned()),
            (_, "degC") => None,
            (p, s) => Some(format!("{p}{s}")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_decode_little_endian_by_type() {
        // INTEGER16 0xFF38 = -200; UNSIGNED24 0x123456; REAL32 0x41200000 = 10.0.
        assert_eq!(
            DataType::INTEGER16.decode(&[0x38, 0xFF]),
            Some(Value::Int(-200))
        );
        assert_eq!(
            DataType(0x16).decode(&[0x56, 0x34, 0x12]),
            Some(Value::UInt(0x12_3456))
        );
        assert_eq!(
            DataType::REAL32.decode(&[0, 0, 0x20, 0x41]),
            Some(Value::Real(10.0))
        );
        assert_eq!(DataType::INTEGER32.decode(&[1, 2]), None);
        assert_eq!(
            DataType::VISIBLE_STRING.decode(b"PT-400\0\0"),
            Some(Value::Text("PT-400".into()))
        );
        assert_eq!(
            DataType::INTEGER16.encode(&Value::Int(-200)),
            Some(vec![0x38, 0xFF])
        );
        assert_eq!(DataType::UNSIGNED8.encode(&Value::UInt(256)), None);
        assert_eq!(DataType::INTEGER8.encode(&Value::Int(-129)), None);
        assert_eq!(
            DataType::UNSIGNED32.encode(&Value::UInt(0x6000_0010)),
            Some(vec![0x10, 0, 0, 0x60])
        );
    }

    #[test]
    fn cia_303_2_units() {
        // The esd CAN-CBX-THERMO manual's examples: 0x002D0000 = degC, 0xFA260000 = uV.
        assert_eq!(PhysicalUnit(0x002D_0000).text().as_deref(), Some("degC"));
        assert_eq!(PhysicalUnit(0xFA26_0000).text().as_deref(), Some("uV"));
        assert_eq!(PhysicalUnit(0x0622_0000).text().as_deref(), Some("MPa"));
        assert_eq!(PhysicalUnit(0x0322_0000).text().as_deref(), Some("kPa"));
        assert_eq!(PhysicalUnit(0x0010_0000).text().as_deref(), Some("rad"));
        assert_eq!(PhysicalUnit(0xFE00_0000).text().as_deref(), Some("%"));
        assert_eq!(PhysicalUnit(0x032D_0000).text(), None);
        assert_eq!(PhysicalUnit(0x0622_0001).text(), None);
        assert_eq!(PhysicalUnit(0x0699_0000).text(), None);
    }
}

//! Electronic Data Sheets and Device Configuration Files (CiA 306): the INI text that
//! describes a device's object dictionary, read into an [`ObjectDictionary`].
//!
//! What is read: `[DeviceInfo]`; object sections `[1018]` with `ParameterName`,
//! `ObjectType` (VAR 0x7 when absent, DOMAIN 0x2, ARRAY 0x8, RECORD 0x9; DEFTYPE and
//! DEFSTRUCT are skipped), `DataType`, `AccessType`, `PDOMapping`, `DefaultValue`,
//! `ParameterValue` (a DCF's configured value, which wins over the default), `LowLimit`,
//! `HighLimit`; subindex sections `[1018sub2]`; `CompactSubObj` arrays with their
//! `[6130Name]` section and a DCF's `[6130Value]` section (the configured values DCF
//! generators such as lely's dcfgen write there); `$NODEID` in integer values (`$NODEID+0x180`,
//! `0x180+$NODEID`). Keys and section names are case-insensitive (CiA 306 4.1); `;` and
//! `#` start a comment line, ` ;` an end-of-line comment. Integers are written as
//! Python's `int(text, 0)` reads them (decimal, `0x`, `0o`, `0b`), since that is how the
//! `canopen` package reads EDS files and its results are this parser's reference
//! (acquire/tests/canopen_eds.rs).
//!
//! No maintained Rust EDS parser fits (ARCHITECTURE.md says why); the INI layer is the
//! few lines below.

use std::collections::BTreeMap;

use super::od::{Access, DataType, Entry, ObjectDictionary, Value};

/// An object's type (CiA 301 table 42).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectType {
    /// 0x7 (and DOMAIN, 0x2): one value at subindex 0.
    Var,
    /// 0x8: entries of one type at subindexes 1.., their count at 0.
    Array,
    /// 0x9: entries of any type.
    Record,
}

/// `[DeviceInfo]`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DeviceInfo {
    /// `VendorName`.
    pub vendor_name: Option<String>,
    /// `VendorNumber`.
    pub vendor_number: Option<u64>,
    /// `ProductName`.
    pub product_name: Option<String>,
    /// `ProductNumber`.
    pub product_number: Option<u64>,
    /// `RevisionNumber`.
    pub revision_number: Option<u64>,
    /// `OrderCode`.
    pub order_code: Option<String>,
}

/// A read EDS (or DCF).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Eds {
    /// The dictionary: each entry's value is its `ParameterValue` if the file has one,
    /// else its `DefaultValue`.
    pub od: ObjectDictionary,
    /// Each object's type.
    pub object_types: BTreeMap<u16, ObjectType>,
    /// The `DefaultValue`s.
    pub defaults: BTreeMap<(u16, u8), Value>,
    /// The `ParameterValue`s (a DCF's configured values).
    pub parameter_values: BTreeMap<(u16, u8), Value>,
    /// `LowLimit` / `HighLimit` of the entries that have them.
    pub limits: BTreeMap<(u16, u8), (Option<i128>, Option<i128>)>,
    /// The `Unit` and `Factor` keys (physical value = raw x factor) of the entries that
    /// have either: not CiA 306, but written by vendors' tools and read by the `canopen`
    /// package, so a vendor-specific object in a PDO decodes with its unit.
    pub scaling: BTreeMap<(u16, u8), (String, f64)>,
    /// `[DeviceInfo]`.
    pub device: DeviceInfo,
}

type Section = BTreeMap<String, String>;

/// INI text -> sections (lower-case names) of keys (lower-case) -> values, in file order
/// of sections; an error names the line.
fn ini(text: &str) -> Result<Vec<(String, Section)>, String> {
    let mut sections: Vec<(String, Section)> = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with(';') || line.starts_with('#') {
            continue;
        }
        if let Some(name) = line.strip_prefix('[') {
            let name = name
                .split_once(']')
                .map(|(s, _)| s.trim().to_ascii_lowercase())
                .ok_or_else(|| format!("line {}: section header without ']'", n + 1))?;
            if sections.iter().any(|(s, _)| *s == name) {
                return Err(format!("line {}: section [{name}] appears twice", n + 1));
            }
            sections.push((name, Section::new()));
            continue;
        }
        let Some((_, section)) = sections.last_mut() else {
            return Err(format!("line {}: a key before the first section", n + 1));
        };
        let at = line
            .find(['=', ':'])
            .ok_or_else(|| format!("line {}: expected KEY=VALUE", n + 1))?;
        let key = line[..at].trim().to_ascii_lowercase();
        let mut value = line[at + 1..].trim();
        // an end-of-line comment: whitespace, then ';'
        if let Some(i) = value
            .char_indices()
            .find(|&(i, c)| c == ';' && i > 0 && value[..i].ends_with(char::is_whitespace))
            .map(|(i, _)| i)
        {
            value = value[..i].trim_end();
        }
        if section.insert(key.clone(), value.to_owned()).is_some() {
            return Err(format!(
                "line {}: key {key} appears twice in its section",
                n + 1
            ));
        }
    }
    Ok(sections)
}

/// An integer as Python's `int(text, 0)` reads it.
fn int0(text: &str) -> Option<i128> {
    let t = text.trim().replace('_', "");
    let (neg, t) = match t.strip_prefix('-') {
        Some(r) => (true, r.to_owned()),
        None => (false, t.strip_prefix('+').unwrap_or(&t).to_owned()),
    };
    let lower = t.to_ascii_lowercase();
    let v = if let Some(h) = lower.strip_prefix("0x") {
        i128::from_str_radix(h, 16).ok()?
    } else if let Some(o) = lower.strip_prefix("0o") {
        i128::from_str_radix(o, 8).ok()?
    } else if let Some(b) = lower.strip_prefix("0b") {
        i128::from_str_radix(b, 2).ok()?
    } else {
        // int("010", 0) is an error in Python: no leading zeros in decimal
        if lower.len() > 1 && lower.starts_with('0') && !lower.bytes().all(|b| b == b'0') {
            return None;
        }
        if lower.is_empty() || !lower.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        lower.parse().ok()?
    };
    Some(if neg { -v } else { v })
}

/// An integer value with `$NODEID` resolved: `$NODEID+0x180`, `0x180+$NODEID`.
fn int_value(text: &str, node: Option<u8>) -> Option<i128> {
    let t: String = text
        .chars()
        .filter(|c| *c != ' ')
        .collect::<String>()
        .to_ascii_uppercase();
    if t.contains("$NODEID") {
        let node = node?;
        let rest = t
            .replacen("+$NODEID", "", 1)
            .replacen("$NODEID+", "", 1)
            .replacen("$NODEID", "", 1);
        return Some(int0(&rest)? + i128::from(node));
    }
    int0(&t)
}

fn value_of(t: DataType, text: &str, node: Option<u8>) -> Option<Value> {
    if t == DataType::VISIBLE_STRING || t == DataType::UNICODE_STRING {
        return Some(Value::Text(text.to_owned()));
    }
    if t == DataType::OCTET_STRING || t == DataType::DOMAIN {
        let hex: String = text.chars().filter(|c| !c.is_whitespace()).collect();
        if !hex.len().is_multiple_of(2) {
            return None;
        }
        let bytes = (0..hex.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(hex.get(i..i + 2)?, 16).ok())
            .collect::<Option<Vec<u8>>>()?;
        return Some(Value::Bytes(bytes));
    }
    if t.is_float() {
        return text.trim().parse::<f64>().ok().map(Value::Real);
    }
    let v = int_value(text, node)?;
    Some(if v < 0 {
        Value::Int(i64::try_from(v).ok()?)
    } else {
        Value::UInt(u64::try_from(v).ok()?)
    })
}

/// A limit of a signed type written in hex is two's complement (as the `canopen` package
/// reads `LowLimit` = 0x8000 of an INTEGER16 as -32768).
fn limit_of(t: DataType, text: &str) -> Option<i128> {
    let v = int0(text)?;
    if t.is_signed()
        && let Some(bits) = t.bits()
        && v >= 1i128 << (bits - 1)
    {
        return Some(v - (1i128 << bits));
    }
    Some(v)
}

/// The section `[index]` or `[indexsubN]` names, if it is an object's.
fn address(name: &str) -> Option<(u16, Option<u8>)> {
    let hex4 = |s: &str| {
        (s.len() == 4)
            .then(|| u16::from_str_radix(s, 16).ok())
            .flatten()
    };
    if let Some((i, s)) = name.split_once("sub") {
        let sub = u8::from_str_radix(s, 16).ok()?;
        return Some((hex4(i)?, Some(sub)));
    }
    Some((hex4(name)?, None))
}

/// The object a section `[xxxxValue]` holds values of.
fn value_section(name: &str) -> Option<u16> {
    let index = name.strip_suffix("value")?;
    (index.len() == 4)
        .then(|| u16::from_str_radix(index, 16).ok())
        .flatten()
}

impl Eds {
    /// Reads EDS/DCF text; `node` resolves `$NODEID` (the file's
    /// `[DeviceComissioning] NodeID` when `None`). An error names the section or line.
    pub fn parse(text: &str, node: Option<u8>) -> Result<Eds, String> {
        let sections = ini(text)?;
        let find = |name: &str| sections.iter().find(|(s, _)| s == name).map(|(_, v)| v);
        let node = node.or_else(|| {
            find("devicecomissioning")
                .and_then(|s| s.get("nodeid"))
                .and_then(|v| int0(v))
                .and_then(|n| u8::try_from(n).ok())
        });
        let mut eds = Eds::default();
        if let Some(d) = find("deviceinfo") {
            let text = |k: &str| d.get(k).cloned();
            let num = |k: &str| {
                d.get(k)
                    .and_then(|v| int0(v))
                    .and_then(|v| u64::try_from(v).ok())
            };
            eds.device = DeviceInfo {
                vendor_name: text("vendorname"),
                vendor_number: num("vendornumber"),
                product_name: text("productname"),
                product_number: num("productnumber"),
                revision_number: num("revisionnumber"),
                order_code: text("ordercode"),
            };
        }
        // `[DummyUsage]`: the data types a PDO may map as padding (CiA 306 4.5.1), entries
        // of their own as the canopen package makes them
        if let Some(d) = find("dummyusage") {
            for i in 1..=7u16 {
                if d.get(&format!("dummy{i:04}")).and_then(|v| int0(v)) == Some(1) {
                    let name = format!("Dummy{i:04}");
                    eds.od.objects.insert(i, name.clone());
                    eds.object_types.insert(i, ObjectType::Var);
                    eds.od.entries.insert(
                        (i, 0),
                        Entry {
                            name,
                            data_type: DataType(i),
                            access: Access::Const,
                            pdo_mappable: false,
                            value: None,
                        },
                    );
                }
            }
        }
        // objects first, then their subindexes (a file may list them in any order)
        let mut compact = Vec::new();
        for (name, fields) in &sections {
            let Some((index, None)) = address(name) else {
                continue;
            };
            let pname = fields
                .get("parametername")
                .ok_or_else(|| format!("[{name}]: no ParameterName"))?;
            let otype = match fields.get("objecttype") {
                None => 7,
                Some(v) => {
                    int0(v).ok_or_else(|| format!("[{name}] ObjectType = {v}: not a number"))?
                }
            };
            match otype {
                0x7 | 0x2 => {
                    let entry = eds.entry(name, fields, node)?;
                    eds.object_types.insert(index, ObjectType::Var);
                    eds.od.objects.insert(index, pname.clone());
                    eds.od.entries.insert((index, 0), entry);
                }
                0x8 | 0x9 => {
                    let kind = if otype == 8 {
                        ObjectType::Array
                    } else {
                        ObjectType::Record
                    };
                    eds.object_types.insert(index, kind);
                    eds.od.objects.insert(index, pname.clone());
                    if otype == 8
                        && let Some(n) = fields.get("compactsubobj")
                    {
                        // sub-indexes 1..=n; 0xFF is reserved (CiA 301: the object's
                        // structure), so an array holds at most 254
                        let n = int0(n)
                            .and_then(|n| u8::try_from(n).ok())
                            .filter(|n| (1..=254).contains(n))
                            .ok_or_else(|| {
                                format!(
                                    "[{name}] CompactSubObj = {n}: expected 1..=254 \
                                     (sub-index 255 is reserved)"
                                )
                            })?;
                        let names = find(&format!("{name}name"));
                        let values = find(&format!("{name}value"));
                        eds.compact(index, name, fields, n, names, values, node)?;
                        compact.push(index);
                    }
                }
                // DEFTYPE, DEFSTRUCT (type definitions): not part of the dictionary
                0x5 | 0x6 | 0x0 => {}
                other => {
                    return Err(format!(
                        "[{name}] ObjectType = 0x{other:X}: not a CiA 301 object type"
                    ));
                }
            }
        }
        // a `[xxxxValue]` section belongs to a CompactSubObj array (CiA 306); elsewhere
        // its values would be dropped without a word
        for (name, _) in &sections {
            if let Some(index) = value_section(name)
                && !compact.contains(&index)
            {
                return Err(format!(
                    "[{name}]: 0x{index:04X} is no CompactSubObj array \
                     (a value section belongs to one; other objects take ParameterValue)"
                ));
            }
        }
        for (name, fields) in &sections {
            let Some((index, Some(sub))) = address(name) else {
                continue;
            };
            match eds.object_types.get(&index) {
                Some(ObjectType::Array | ObjectType::Record) => {
                    let entry = eds.entry(name, fields, node)?;
                    eds.od.entries.insert((index, sub), entry);
                }
                // a subindex of a VAR: the canopen package ignores it too
                Some(ObjectType::Var) => {}
                None => return Err(format!("[{name}]: no section [{index:04x}] for its object")),
            }
        }
        Ok(eds)
    }

    /// One VAR entry (an object's or a subindex's section).
    fn entry(&mut self, name: &str, f: &Section, node: Option<u8>) -> Result<Entry, String> {
        let pname = f
            .get("parametername")
            .ok_or_else(|| format!("[{name}]: no ParameterName"))?;
        let t = f
            .get("datatype")
            .ok_or_else(|| format!("[{name}]: no DataType"))?;
        let t = int0(t)
            .and_then(|t| u16::try_from(t).ok())
            .map(DataType)
            .ok_or_else(|| format!("[{name}] DataType = {t}: not a number"))?;
        let access = match f.get("accesstype") {
            Some(a) => Access::from_keyword(a).ok_or_else(|| {
                format!("[{name}] AccessType = {a}: expected ro, wo, rw, rwr, rww or const")
            })?,
            None => return Err(format!("[{name}]: no AccessType")),
        };
        let pdo_mappable = match f.get("pdomapping") {
            Some(v) => {
                int0(v).ok_or_else(|| format!("[{name}] PDOMapping = {v}: expected 0 or 1"))? != 0
            }
            None => false,
        };
        let address = address(name).map(|(i, s)| (i, s.unwrap_or(0)));
        let default = f.get("defaultvalue").and_then(|v| value_of(t, v, node));
        let param = f.get("parametervalue").and_then(|v| value_of(t, v, node));
        if let Some(a) = address {
            if let Some(d) = &default {
                self.defaults.insert(a, d.clone());
            }
            if let Some(p) = &param {
                self.parameter_values.insert(a, p.clone());
            }
            let lo = f.get("lowlimit").and_then(|v| limit_of(t, v));
            let hi = f.get("highlimit").and_then(|v| limit_of(t, v));
            if lo.is_some() || hi.is_some() {
                self.limits.insert(a, (lo, hi));
            }
            // as the canopen package: a Factor that is no number is left out
            let unit = f.get("unit").cloned();
            let factor = f.get("factor").and_then(|v| v.trim().parse::<f64>().ok());
            if unit.is_some() || factor.is_some() {
                self.scaling
                    .insert(a, (unit.unwrap_or_default(), factor.unwrap_or(1.0)));
            }
        }
        Ok(Entry {
            name: pname.clone(),
            data_type: t,
            access,
            pdo_mappable,
            value: param.or(default),
        })
    }

    /// A `CompactSubObj` array (CiA 306 4.5.2.3): sub 0 = the count, read-only; subs
    /// 1..=n alike, named by the `[indexName]` section, else the object's
    /// `ParameterName` followed by the sub-index in decimal (`Pre-defined error field10`,
    /// as lely's dcf.c forms them); configured by the `[indexValue]` section of a DCF
    /// (`NrOfEntries=`, then `k=value` for sub-index k, decimal), which wins over
    /// `ParameterValue` and `DefaultValue`.
    #[allow(clippy::too_many_arguments)]
    fn compact(
        &mut self,
        index: u16,
        name: &str,
        fields: &Section,
        n: u8,
        names: Option<&Section>,
        values: Option<&Section>,
        node: Option<u8>,
    ) -> Result<(), String> {
        let template = self.entry(name, fields, node)?;
        self.defaults.remove(&(index, 0));
        let param = self.parameter_values.remove(&(index, 0));
        let limits = self.limits.remove(&(index, 0));
        let scaling = self.scaling.remove(&(index, 0));
        self.od.entries.insert(
            (index, 0),
            Entry {
                name: "Number of entries".into(),
                data_type: DataType::UNSIGNED8,
                access: Access::ReadOnly,
                pdo_mappable: false,
                value: Some(Value::UInt(u64::from(n))),
            },
        );
        let default = template.value.clone();
        for k in 1..=n {
            let sub_name = names
                .and_then(|s| s.get(&k.to_string()))
                .cloned()
                .unwrap_or_else(|| format!("{}{k}", template.name));
            if let Some(d) = &default {
                self.defaults.insert((index, k), d.clone());
            }
            if let Some(l) = limits {
                self.limits.insert((index, k), l);
            }
            if let Some(sc) = &scaling {
                self.scaling.insert((index, k), sc.clone());
            }
            if let Some(p) = &param {
                self.parameter_values.insert((index, k), p.clone());
            }
            self.od.entries.insert(
                (index, k),
                Entry {
                    name: sub_name,
                    ..template.clone()
                },
            );
        }
        if let Some(values) = values {
            self.compact_values(index, name, n, template.data_type, values, node)?;
        }
        Ok(())
    }

    /// The `[indexValue]` section of a CompactSubObj array: `NrOfEntries` = the number
    /// of `k=value` lines that follow, k the sub-index in decimal, 1..=n.
    fn compact_values(
        &mut self,
        index: u16,
        name: &str,
        n: u8,
        t: DataType,
        values: &Section,
        node: Option<u8>,
    ) -> Result<(), String> {
        let section = format!("{name}value");
        let mut listed = 0usize;
        for (key, text) in values {
            if key == "nrofentries" {
                continue;
            }
            let k = key
                .parse::<u8>()
                .ok()
                .filter(|k| (1..=n).contains(k) && *key == k.to_string())
                .ok_or_else(|| {
                    format!(
                        "[{section}] {key} = {text}: expected a sub-index 1..={n} \
                         (CompactSubObj = {n}) in decimal"
                    )
                })?;
            let v = value_of(t, text, node).ok_or_else(|| {
                format!(
                    "[{section}] {k} = {text}: not a value of data type 0x{:04X}",
                    t.0
                )
            })?;
            self.parameter_values.insert((index, k), v.clone());
            if let Some(e) = self.od.entries.get_mut(&(index, k)) {
                e.value = Some(v);
            }
            listed += 1;
        }
        let count = values
            .get("nrofentries")
            .ok_or_else(|| format!("[{section}]: no NrOfEntries"))?;
        if int0(count) != Some(listed as i128) {
            return Err(format!(
                "[{section}] NrOfEntries = {count}, but the section lists {listed} values"
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EDS: &str = "[DeviceInfo]\nVendorName=hydrobench\nVendorNumber=0x4842\nProductName=PT-2 ; two channels\n\n\
[1000]\nParameterName=Device type\nDataType=0x0007\nAccessType=ro\nDefaultValue=0x00020194\n\n\
[1018]\nParameterName=Identity object\nObjectType=0x9\nSubNumber=2\n\n\
[1018sub0]\nParameterName=Highest sub-index supported\nDataType=0x0005\nAccessType=const\nDefaultValue=1\n\n\
[1018sub1]\nParameterName=Vendor-ID\nDataType=0x0007\nAccessType=ro\nDefaultValue=0x4842\n\n\
[1800sub1]\nParameterName=COB-ID used by TPDO\nDataType=0x0007\nAccessType=rw\nDefaultValue=$NODEID+0x180\n\n\
[1800]\nParameterName=TPDO communication parameter\nObjectType=0x9\n\n\
[9130]\nParameterName=AI input PV\nObjectType=0x8\nCompactSubObj=2\nDataType=0x0004\nAccessType=ro\nPDOMapping=1\nLowLimit=0x80000000\n\n\
[9130Name]\nNrOfEntries=2\n1=AI input PV piston\n2=AI input PV rod\n";

    #[test]
    fn eds_sections_become_entries() -> Result<(), String> {
        let eds = Eds::parse(EDS, Some(5))?;
        assert_eq!(eds.device.product_name.as_deref(), Some("PT-2"));
        assert_eq!(eds.device.vendor_number, Some(0x4842));
        assert_eq!(eds.od.value(0x1000, 0), Some(&Value::UInt(0x0002_0194)));
        assert_eq!(eds.od.value(0x1800, 1), Some(&Value::UInt(0x185)));
        assert_eq!(eds.object_types[&0x1018], ObjectType::Record);
        let pv = eds.od.get(0x9130, 2).ok_or("0x9130:02")?;
        assert_eq!(
            (pv.name.as_str(), pv.data_type, pv.pdo_mappable),
            ("AI input PV rod", DataType::INTEGER32, true)
        );
        assert_eq!(eds.od.value(0x9130, 0), Some(&Value::UInt(2)));
        assert_eq!(eds.limits[&(0x9130, 1)], (Some(-2_147_483_648), None));
        Ok(())
    }

    const COMPACT: &str = "[1A00]\nParameterName=TPDO mapping parameter 1\nObjectType=0x8\n\
CompactSubObj=2\nDataType=0x0007\nAccessType=rw\nDefaultValue=0\n\n\
[1003]\nParameterName=Pre-defined error field\nObjectType=0x8\nCompactSubObj=10\n\
DataType=0x0007\nAccessType=ro\n";

    #[test]
    fn compact_value_section_configures_its_sub_indexes() -> Result<(), String> {
        let text =
            format!("{COMPACT}\n[1A00Value]\nNrOfEntries=2\n1=0x61300220\n2=$NODEID+0x61500100\n");
        let eds = Eds::parse(&text, Some(8))?;
        assert_eq!(eds.od.value(0x1A00, 0), Some(&Value::UInt(2)));
        assert_eq!(eds.od.value(0x1A00, 1), Some(&Value::UInt(0x6130_0220)));
        assert_eq!(eds.od.value(0x1A00, 2), Some(&Value::UInt(0x6150_0108)));
        assert_eq!(eds.defaults[&(0x1A00, 2)], Value::UInt(0));
        assert_eq!(eds.parameter_values[&(0x1A00, 1)], Value::UInt(0x6130_0220));
        // no Name section: ParameterName and the sub-index in decimal
        assert_eq!(
            eds.od.get(0x1003, 10).map(|e| e.name.as_str()),
            Some("Pre-defined error field10")
        );
        assert_eq!(eds.od.value(0x1003, 10), None);
        Ok(())
    }

    #[test]
    fn broken_value_sections_are_refused() {
        let cases = [
            (
                "[1A00Value]\nNrOfEntries=2\n1=0x61300220\n",
                "NrOfEntries = 2, but the section lists 1 values",
            ),
            (
                "[1A00Value]\nNrOfEntries=1\n3=0x61300220\n",
                "3 = 0x61300220: expected a sub-index 1..=2",
            ),
            (
                "[1A00Value]\nNrOfEntries=1\n01=0x61300220\n",
                "01 = 0x61300220: expected a sub-index 1..=2",
            ),
            ("[1A00Value]\n1=0x61300220\n", "[1a00value]: no NrOfEntries"),
            (
                "[1A00Value]\nNrOfEntries=1\n1=sixty\n",
                "1 = sixty: not a value of data type 0x0007",
            ),
            (
                "[1000]\nParameterName=Device type\nDataType=7\nAccessType=ro\n[1000Value]\nNrOfEntries=0\n",
                "[1000value]: 0x1000 is no CompactSubObj array",
            ),
            ("[1003Value]\nNrOfEntries=0\n", ""),
        ];
        for (extra, want) in cases {
            let got = Eds::parse(&format!("{COMPACT}\n{extra}"), Some(8));
            match (want, got) {
                ("", got) => assert!(got.is_ok(), "{extra}: {got:?}"),
                (want, Err(e)) => assert!(e.contains(want), "{extra}: {e}"),
                (_, Ok(_)) => panic!("{extra}: accepted"),
            }
        }
    }

    #[test]
    fn compact_sub_obj_is_1_to_254() {
        let array = |n: &str| {
            format!(
                "[1003]\nParameterName=e\nObjectType=0x8\nCompactSubObj={n}\nDataType=7\nAccessType=ro\n"
            )
        };
        let eds = Eds::parse(&array("254"), None).expect("254 sub-indexes");
        assert_eq!(eds.od.value(0x1003, 0), Some(&Value::UInt(254)));
        assert!(eds.od.get(0x1003, 254).is_some());
        for n in ["255", "0", "256"] {
            let e = Eds::parse(&array(n), None).expect_err(n);
            assert!(
                e.contains(&format!("CompactSubObj = {n}: expected 1..=254")),
                "{e}"
            );
        }
    }

    #[test]
    fn python_integer_literals_and_node_id() {
        assert_eq!(int0("0x1F"), Some(31));
        assert_eq!(int0("-12"), Some(-12));
        assert_eq!(int0("0b101"), Some(5));
        assert_eq!(int0("010"), None);
        assert_eq!(int0("0"), Some(0));
        assert_eq!(int_value("0x180 + $NODEID", Some(6)), Some(0x186));
        assert_eq!(int_value("$nodeid+0x600", Some(0x7F)), Some(0x67F));
        assert_eq!(int_value("$NODEID+0x600", None), None);
    }

    #[test]
    fn broken_files_name_their_section() {
        let e =
            Eds::parse("[1000]\nParameterName=x\nAccessType=ro\n", None).expect_err("no DataType");
        assert!(e.contains("[1000]: no DataType"), "{e}");
        let e = Eds::parse(
            "[2000sub1]\nParameterName=x\nDataType=5\nAccessType=ro\n",
            None,
        )
        .expect_err("orphan");
        assert!(e.contains("[2000sub1]"), "{e}");
        let e = Eds::parse("[1000]\nParameterName=a\n[1000]\n", None).expect_err("twice");
        assert!(e.contains("appears twice"), "{e}");
    }
}

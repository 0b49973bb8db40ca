//! Transmit PDOs: their communication parameters (0x1800 + n) and mappings (0x1A00 + n),
//! read from an object dictionary, and the DBC text that decodes them, so a transmitter
//! decodes through the one decoder ([`crate::decode`]) without a DBC of its own.
//!
//! The generated names: message `N5_TPDO1`, signal `N5_9130_01` (node, index,
//! subindex), so that stand.toml's `node = 5, object = 0x9130, subindex = 1` finds its
//! signal whichever TPDO maps it.

use std::fmt::Write;

use super::od::{DataType, ObjectDictionary, Value};

/// The DBC signal name of (node, index, subindex): `N5_9130_01`.
pub fn signal_name(node: u8, index: u16, sub: u8) -> String {
    format!("N{node}_{index:04X}_{sub:02X}")
}

/// One object mapped into a PDO.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mapped {
    /// Index (a data-type index 0x0001..=0x0007 is a dummy: bits skipped).
    pub index: u16,
    /// Subindex.
    pub sub: u8,
    /// Length in bits.
    pub bits: u8,
}

impl Mapped {
    /// A mapping entry (CiA 301 7.5.2.36: index << 16 | subindex << 8 | bits).
    pub fn from_entry(v: u32) -> Mapped {
        Mapped {
            index: (v >> 16) as u16,
            sub: (v >> 8) as u8,
            bits: v as u8,
        }
    }

    /// CiA 301's dummy mapping (a data type's index): the bits are skipped.
    pub fn is_dummy(&self) -> bool {
        (0x0001..=0x0007).contains(&self.index)
    }
}

/// A transmit PDO.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Tpdo {
    /// The node.
    pub node: u8,
    /// PDO number, 1..=512 (0x1800 + number - 1).
    pub number: u16,
    /// CAN identifier (COB-ID bits 28..0).
    pub id: u32,
    /// 29-bit identifier (COB-ID bit 29).
    pub extended: bool,
    /// Transmission type (sub 2): 0xFE/0xFF event-driven, 1..=240 every n-th SYNC.
    pub transmission: u8,
    /// Event timer \[ms\] (sub 5), 0 when not set.
    pub event_timer_ms: u16,
    /// The mapped objects, in frame order.
    pub objects: Vec<Mapped>,
}

impl Tpdo {
    /// Its DBC message name: `N5_TPDO1`.
    pub fn message_name(&self) -> String {
        format!("N{}_TPDO{}", self.node, self.number)
    }

    /// Frame length in bytes.
    pub fn len(&self) -> usize {
        let bits: u32 = self.objects.iter().map(|m| u32::from(m.bits)).sum();
        bits.div_ceil(8) as usize
    }

    /// Maps no object.
    pub fn is_empty(&self) -> bool {
        self.objects.is_empty()
    }
}

fn u(od: &ObjectDictionary, index: u16, sub: u8) -> Option<u64> {
    od.value(index, sub).and_then(Value::as_u64)
}

/// The valid TPDOs `od` defines for `node` (COB-ID bit 31 clear, at least one object
/// mapped); an error names the entry that is missing or wrong.
pub fn tpdos(od: &ObjectDictionary, node: u8) -> Result<Vec<Tpdo>, String> {
    let mut out = Vec::new();
    for n in 0..512u16 {
        let (comm, map) = (0x1800 + n, 0x1A00 + n);
        let Some(cob) = u(od, comm, 1) else {
            continue;
        };
        if cob & 0x8000_0000 != 0 {
            continue;
        }
        let count = u(od, map, 0).ok_or_else(|| {
            format!(
                "TPDO{}: 0x{map:04X}:00 (number of mapped objects) has no value",
                n + 1
            )
        })?;
        if count > 64 {
            return Err(format!(
                "TPDO{}: 0x{map:04X}:00 = {count}: at most 64 objects",
                n + 1
            ));
        }
        let mut objects = Vec::new();
        for k in 1..=count as u8 {
            let v = u(od, map, k).ok_or_else(|| {
                format!("TPDO{}: mapping 0x{map:04X}:{k:02X} has no value", n + 1)
            })?;
            let m = Mapped::from_entry(v as u32);
            if m.bits == 0 {
                return Err(format!(
                    "TPDO{}: mapping 0x{map:04X}:{k:02X} = 0x{v:08X} maps 0 bits",
                    n + 1
                ));
            }
            objects.push(m);
        }
        let tpdo = Tpdo {
            node,
            number: n + 1,
            id: (cob & 0x1FFF_FFFF) as u32,
            extended: cob & 0x2000_0000 != 0,
            transmission: u(od, comm, 2).unwrap_or(0xFF) as u8,
            event_timer_ms: u(od, comm, 5).unwrap_or(0) as u16,
            objects,
        };
        if tpdo.len() > 8 {
            return Err(format!(
                "TPDO{}: maps {} bytes, a classic CAN PDO carries at most 8",
                n + 1,
                tpdo.len()
            ));
        }
        if !tpdo.is_empty() {
            out.push(tpdo);
        }
    }
    Ok(out)
}

/// How one mapped object decodes: data type, scaling and unit.
#[derive(Debug, Clone, PartialEq)]
pub struct SignalSpec {
    /// The object's data type.
    pub data_type: DataType,
    /// Physical value = raw * factor.
    pub factor: f64,
    /// Unit text (as the DBC and stand.toml spell it).
    pub unit: String,
    /// A comment (the object's name).
    pub comment: String,
}

/// The DBC text of `tpdos`, and of the protocol messages of `nodes` (so that a
/// recording decodes them too, and counts none as unknown: `NMT` on 0x000 with its
/// command and node, per node `N5_EMCY` (error code, error register, vendor bytes),
/// `N5_SDO_Response` / `N5_SDO_Request` (command specifier byte, index, subindex, data)
/// and `N5_Heartbeat` (the NMT state, with CiA 301's names as value descriptions)).
/// `spec` tells how each mapped object decodes (an error names the object). Integer
/// values get their raw range as the DBC range; floats are `SIG_VALTYPE_` 1 (REAL32) or
/// 2 (REAL64).
pub fn dbc_text(
    tpdos: &[Tpdo],
    nodes: &[u8],
    spec: &dyn Fn(u8, &Mapped) -> Result<SignalSpec, String>,
) -> Result<String, String> {
    let mut bo = String::new();
    let mut cm = String::new();
    let mut valtype = String::new();
    let mut val = String::new();
    if !nodes.is_empty() {
        bo.push_str(
            "BO_ 0 NMT: 2 Vector__XXX\n SG_ NMT_Command : 0|8@1+ (1,0) [0|255] \"\" Vector__XXX\n SG_ NMT_Node : 8|8@1+ (1,0) [0|127] \"\" Vector__XXX\n\n",
        );
        val.push_str("VAL_ 0 NMT_Command 1 \"start\" 2 \"stop\" 128 \"enter pre-operational\" 129 \"reset node\" 130 \"reset communication\" ;\n");
    }
    for &n in nodes {
        let (emcy, resp, req, hb) = (
            super::emcy_id(n),
            super::sdo_response_id(n),
            super::sdo_request_id(n),
            super::heartbeat_id(n),
        );
        let _ = write!(
            bo,
            "BO_ {emcy} N{n}_EMCY: 8 Vector__XXX\n SG_ N{n}_EMCY_Code : 0|16@1+ (1,0) [0|65535] \"\" Vector__XXX\n SG_ N{n}_EMCY_Register : 16|8@1+ (1,0) [0|255] \"\" Vector__XXX\n SG_ N{n}_EMCY_Vendor : 24|40@1+ (1,0) [0|1099511627775] \"\" Vector__XXX\n\n"
        );
        for (id, what) in [(resp, "Response"), (req, "Request")] {
            let _ = write!(
                bo,
                "BO_ {id} N{n}_SDO_{what}: 8 Vector__XXX\n SG_ N{n}_SDO_{what}_Command : 0|8@1+ (1,0) [0|255] \"\" Vector__XXX\n SG_ N{n}_SDO_{what}_Index : 8|16@1+ (1,0) [0|65535] \"\" Vector__XXX\n SG_ N{n}_SDO_{what}_Subindex : 24|8@1+ (1,0) [0|255] \"\" Vector__XXX\n SG_ N{n}_SDO_{what}_Data : 32|32@1+ (1,0) [0|4294967295] \"\" Vector__XXX\n\n"
            );
        }
        let _ = write!(
            bo,
            "BO_ {hb} N{n}_Heartbeat: 1 Vector__XXX\n SG_ N{n}_NMT_State : 0|7@1+ (1,0) [0|127] \"\" Vector__XXX\n\n"
        );
        let _ = writeln!(
            val,
            "VAL_ {hb} N{n}_NMT_State 0 \"boot-up\" 4 \"stopped\" 5 \"operational\" 127 \"pre-operational\" ;"
        );
    }
    for p in tpdos {
        let dbc_id = if p.extended { p.id | 0x8000_0000 } else { p.id };
        let _ = writeln!(
            bo,
            "BO_ {dbc_id} {}: {} Vector__XXX",
            p.message_name(),
            p.len()
        );
        let mut bit = 0u32;
        for m in &p.objects {
            if m.is_dummy() {
                bit += u32::from(m.bits);
                continue;
            }
            let s = spec(p.node, m)?;
            let name = signal_name(p.node, m.index, m.sub);
            let what = || {
                format!(
                    "node {} TPDO{} object 0x{:04X}:{:02X}",
                    p.node, p.number, m.index, m.sub
                )
            };
            if let Some(bits) = s.data_type.bits() {
                if bits != u32::from(m.bits) {
                    return Err(format!(
                        "{}: mapped with {} bits, its type {} has {bits}",
                        what(),
                        m.bits,
                        s.data_type.name()
                    ));
                }
            } else {
                return Err(format!(
                    "{}: a {} cannot be decoded from a PDO",
                    what(),
                    s.data_type.name()
                ));
            }
            let bits = u32::from(m.bits);
            let sign = if s.data_type.is_signed() || s.data_type.is_float() {
                '-'
            } else {
                '+'
            };
            let (lo, hi) = if s.data_type.is_float() {
                (0.0, 0.0)
            } else if s.data_type.is_signed() {
                let h = (1i128 << (bits - 1)) as f64;
                (-h * s.factor, (h - 1.0) * s.factor)
            } else {
                (0.0, (((1u128 << bits) - 1) as f64) * s.factor)
            };
            let _ = writeln!(
                bo,
                " SG_ {name} : {bit}|{bits}@1{sign} ({},0) [{}|{}] \"{}\" Vector__XXX",
                ryu::Buffer::new().format(s.factor),
                ryu::Buffer::new().format(lo),
                ryu::Buffer::new().format(hi),
                s.unit
            );
            let comment = s.comment.replace('"', "'");
            let _ = writeln!(cm, "CM_ SG_ {dbc_id} {name} \"{comment}\";");
            if s.data_type == DataType::REAL32 {
                let _ = writeln!(valtype, "SIG_VALTYPE_ {dbc_id} {name} : 1;");
            } else if s.data_type == DataType::REAL64 {
                let _ = writeln!(valtype, "SIG_VALTYPE_ {dbc_id} {name} : 2;");
            }
            bit += bits;
        }
        bo.push('\n');
    }
    Ok(format!(
        "VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_:\n\n{bo}{cm}{val}{valtype}"
    ))
}

/// `base` (a DBC) with the messages, comments and value types of `generated` (made by
/// [`dbc_text`]) added: messages after the last `BO_` block, the rest at the end.
pub fn merge_dbc(base: &str, generated: &str) -> String {
    let body_start = generated.find("BO_ ").unwrap_or(generated.len());
    let rest = &generated[body_start..];
    let attrs_at = ["\nCM_ ", "\nVAL_ ", "\nSIG_VALTYPE_ "]
        .iter()
        .filter_map(|k| rest.find(k))
        .min()
        .map_or(rest.len(), |i| i + 1);
    let (messages, tail) = rest.split_at(attrs_at);
    // The first line after the base's messages that starts another section.
    let mut insert_at = base.len();
    let mut seen_bo = false;
    let mut offset = 0;
    for line in base.split_inclusive('\n') {
        let t = line.trim_start();
        if t.starts_with("BO_ ") {
            seen_bo = true;
        } else if seen_bo
            && [
                "CM_ ",
                "BA_DEF_",
                "BA_ ",
                "VAL_ ",
                "SIG_VALTYPE_ ",
                "BO_TX_BU_ ",
                "VAL_TABLE_ ",
                "SG_MUL_VAL_ ",
                "EV_ ",
                "SIG_GROUP_ ",
            ]
            .iter()
            .any(|k| t.starts_with(k))
        {
            insert_at = offset;
            break;
        }
        offset += line.len();
    }
    let mut out = String::with_capacity(base.len() + generated.len());
    out.push_str(&base[..insert_at]);
    if !out.ends_with("\n\n") {
        out.push('\n');
    }
    out.push_str(messages);
    out.push_str(&base[insert_at..]);
    if !out.ends_with('\n') {
        out.push('\n');
    }
    out.push_str(tail);
    out
}

#[cfg(test)]
mod tests {
    use super::super::od::{Access, Entry};
    use super::*;

    fn var(od: &mut ObjectDictionary, index: u16, sub: u8, t: DataType, v: u64) {
        od.insert(
            index,
            sub,
            Entry {
                name: format!("0x{index:04X}:{sub}"),
                data_type: t,
                access: Access::ReadOnly,
                pdo_mappable: false,
                value: Some(Value::UInt(v)),
            },
        );
    }

    fn two_channel() -> ObjectDictionary {
        let mut od = ObjectDictionary::default();
        var(&mut od, 0x1800, 1, DataType::UNSIGNED32, 0x4000_0185);
        var(&mut od, 0x1800, 2, DataType::UNSIGNED8, 0xFE);
        var(&mut od, 0x1800, 5, DataType::UNSIGNED16, 1);
        var(&mut od, 0x1A00, 0, DataType::UNSIGNED8, 2);
        var(&mut od, 0x1A00, 1, DataType::UNSIGNED32, 0x9130_0120);
        var(&mut od, 0x1A00, 2, DataType::UNSIGNED32, 0x9130_0220);
        // TPDO2 disabled (bit 31)
        var(&mut od, 0x1801, 1, DataType::UNSIGNED32, 0x8000_0285);
        od
    }

    #[test]
    fn mappings_read_from_the_dictionary() -> Result<(), String> {
        let tpdos = tpdos(&two_channel(), 5)?;
        assert_eq!(tpdos.len(), 1);
        let p = &tpdos[0];
        assert_eq!(
            (p.id, p.extended, p.transmission, p.event_timer_ms),
            (0x185, false, 0xFE, 1)
        );
        assert_eq!(
            p.objects[1],
            Mapped {
                index: 0x9130,
                sub: 2,
                bits: 32
            }
        );
        assert_eq!((p.len(), p.message_name()), (8, "N5_TPDO1".to_owned()));
        let mut od = two_channel();
        var(&mut od, 0x1A00, 0, DataType::UNSIGNED8, 3);
        let e = super::tpdos(&od, 5).expect_err("sub 3 missing");
        assert!(e.contains("0x1A00:03"), "{e}");
        Ok(())
    }

    #[test]
    fn generated_dbc_decodes_a_tpdo_through_the_decoder() -> Result<(), Box<dyn std::error::Error>>
    {
        let tpdos = tpdos(&two_channel(), 5)?;
        let text = dbc_text(&tpdos, &[5], &|_, m| {
            Ok(SignalSpec {
                data_type: DataType::INTEGER32,
                factor: 0.1,
                unit: "kPa".into(),
                comment: format!("AI PV {}", m.sub),
            })
        })?;
        let stand = crate::stand::StandConfig::from_toml_str(
            "[stand]\nname = \"t\"\n[canopen]\n[[canopen.nodes]]\nid = 5\n[roles.p_rod]\nnode = 5\nobject = 0x9130\nsubindex = 2\nunit = \"kPa\"\nvalid = [0.0, 40.0]\n",
        )?;
        let decoder = crate::decode::Decoder::new(&text, &stand)?;
        // ch 1 = 123456 (12345.6 kPa), ch 2 = -15 (-1.5 kPa = -0.0015 MPa)
        let mut payload = 123_456i32.to_le_bytes().to_vec();
        payload.extend_from_slice(&(-15i32).to_le_bytes());
        let frame = crate::frame::Frame::data(0, 0, 0x185, &payload);
        let mut got = Vec::new();
        decoder.decode(&frame, &mut |s| got.push((s.role, s.value)));
        assert_eq!(got.len(), 2);
        assert!((got[0].1 - 12_345.6).abs() < 1e-9, "{got:?}");
        assert_eq!(got[1].0, Some(crate::stand::Role::PRod));
        assert!((got[1].1 - -0.0015).abs() < 1e-12, "{got:?}");
        // the protocol messages decode too: 705#7F = node 5 pre-operational, 000#0105
        let mut state = Vec::new();
        for f in [
            crate::frame::Frame::data(0, 0, 0x705, &[0x7F]),
            crate::frame::Frame::data(0, 0, 0x000, &[0x01, 0x05]),
            crate::frame::Frame::data(
                0,
                0,
                0x585,
                &[0x43, 0x00, 0x10, 0x00, 0x94, 0x01, 0x04, 0x00],
            ),
        ] {
            decoder.decode(&f, &mut |s| {
                state.push((decoder.signal_name(&s).to_owned(), s.value))
            });
        }
        let want = [
            ("N5_NMT_State", 127.0),
            ("NMT_Command", 1.0),
            ("NMT_Node", 5.0),
            ("N5_SDO_Response_Command", 67.0),
            ("N5_SDO_Response_Index", 4096.0),
            ("N5_SDO_Response_Subindex", 0.0),
            ("N5_SDO_Response_Data", 262_548.0),
        ];
        let want: Vec<(String, f64)> = want.iter().map(|(n, v)| ((*n).to_owned(), *v)).collect();
        assert_eq!(state, want);
        // merged into the stand's DBC, both decode
        let merged = merge_dbc(crate::STAND_DBC, &text);
        let decoder = crate::decode::Decoder::new(&merged, &stand)?;
        assert!(decoder.message_index(0x185, false).is_some());
        assert!(decoder.message_index(0x101, false).is_some());
        Ok(())
    }
}

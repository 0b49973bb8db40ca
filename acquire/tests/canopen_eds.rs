//! Differential test of the EDS/DCF reader (`canopen::eds`) against the Python `canopen`
//! package 2.4 (tests/requirements.txt), the CANopen stack most labs script with: for each
//! file under tests/data/eds/ (written to cover VAR/ARRAY/RECORD objects, CompactSubObj
//! with a Name section, `$NODEID`, DCF ParameterValue, DummyUsage and a dummy mapping,
//! REAL32, strings, octet strings, signed hex limits, comments, CRLF), every entry's name,
//! data type, access, PDO-mapping flag, default, configured value and limits, the device
//! information, and every TPDO's COB-ID, transmission type, event timer and mapped
//! objects must equal the package's.
//!
//! Differences by design (docs/canopen.md, "EDS and DCF files"):
//! - sub 0 of a CompactSubObj array is, per CiA 306 4.5.2.3, read-only and holds the
//!   number of entries; the package leaves it read-write without a value. Its name and
//!   type are compared, not its access and value.
//! - a CompactSubObj array without a `[xxxxName]` section: the package lists sub 0 and 1
//!   and makes 2..=254 when asked, sub 1 named `ParameterName`, sub k
//!   `ParameterName_k` (k in hex); ours are `ParameterName` + k in decimal (CiA 306,
//!   lely). Both rules are asserted, and the rest of each entry is compared.
//! - a DCF's `[xxxxValue]` sections (configured values of CompactSubObj arrays): the
//!   package does not read them. The values are checked against the fixture's text as
//!   listed in the test, and a TPDO whose mapping the package therefore cannot read
//!   is checked the same way.

mod common;

use std::process::Command;

use hydrobench_acquire::canopen::eds::{Eds, ObjectType};
use hydrobench_acquire::canopen::od::Value;
use hydrobench_acquire::canopen::pdo;
use serde_json::{Value as Json, json};

fn value_json(v: Option<&Value>) -> Json {
    match v {
        None => Json::Null,
        Some(Value::Int(i)) => json!(i),
        Some(Value::UInt(u)) => json!(u),
        Some(Value::Real(x)) => json!(x),
        Some(Value::Text(s)) => json!(s),
        Some(Value::Bytes(b)) => {
            json!({"bytes": b.iter().map(|x| format!("{x:02x}")).collect::<String>()})
        }
    }
}

fn peer(file: &str, node: u8) -> Json {
    let path = format!("{}/tests/data/eds/{file}", env!("CARGO_MANIFEST_DIR"));
    let script = format!("{}/tests/canopen_eds_peer.py", env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(common::python())
        .args([&script, &path, &node.to_string()])
        .output()
        .expect("running the canopen peer");
    assert!(
        out.status.success(),
        "canopen peer on {file}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("peer JSON")
}

/// What one comparison covered.
struct Compared {
    /// Entries the package lists (made on demand included).
    entries: usize,
    /// Our enabled TPDOs.
    tpdos: Vec<pdo::Tpdo>,
    /// TPDO numbers whose map the package could not read (not compared).
    unread: Vec<u16>,
}

/// The objects whose section carries `CompactSubObj`, and those with a `[xxxxName]`
/// section, from the file's text.
fn compact_arrays(text: &str) -> (Vec<u16>, Vec<u16>) {
    let (mut compact, mut named) = (Vec::new(), Vec::new());
    let mut section = String::new();
    for line in text.lines().map(str::trim) {
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = name.to_ascii_lowercase();
            if let Some(i) = section.strip_suffix("name")
                && let Ok(i) = u16::from_str_radix(i, 16)
            {
                named.push(i);
            }
        } else if line.to_ascii_lowercase().starts_with("compactsubobj")
            && let Ok(i) = u16::from_str_radix(&section, 16)
        {
            compact.push(i);
        }
    }
    (compact, named)
}

/// Compares one file. `configured` are the values the file's `[xxxxValue]` sections
/// set (written out from the fixture's text), which the package does not read.
fn compare(file: &str, node: u8, configured: &[((u16, u8), u64)]) -> Compared {
    let path = format!("{}/tests/data/eds/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("EDS text");
    let eds = Eds::parse(&text, Some(node)).unwrap_or_else(|e| panic!("{file}: {e}"));
    let theirs = peer(file, node);

    // objects: names and kinds
    let objects = theirs["objects"].as_object().expect("objects");
    assert_eq!(
        objects.len(),
        eds.od.objects.len(),
        "{file}: number of objects"
    );
    for (index, o) in objects {
        let index: u16 = index.parse().expect("index");
        let kind = match eds.object_types.get(&index) {
            Some(ObjectType::Var) => "var",
            Some(ObjectType::Array) => "array",
            Some(ObjectType::Record) => "record",
            None => panic!("{file}: object 0x{index:04X} missing"),
        };
        assert_eq!(o["kind"], kind, "{file}: kind of 0x{index:04X}");
        assert_eq!(
            o["name"],
            eds.od.objects[&index].as_str(),
            "{file}: name of 0x{index:04X}"
        );
    }

    // entries, with those the package makes on demand for the subs ours has
    let (compact, named) = compact_arrays(&text);
    let mut entries: Vec<&Json> = theirs["entries"]
        .as_array()
        .expect("entries")
        .iter()
        .collect();
    for (index, made) in theirs["on_demand"].as_object().expect("on_demand") {
        let index: u16 = index.parse().expect("index");
        entries.extend(made.as_array().expect("made").iter().filter(|e| {
            eds.od
                .get(index, e["sub"].as_u64().expect("sub") as u8)
                .is_some()
        }));
    }
    assert_eq!(
        entries.len(),
        eds.od.entries.len(),
        "{file}: number of entries"
    );
    let mut seen_configured = 0;
    for e in &entries {
        let (index, sub) = (
            e["index"].as_u64().expect("index") as u16,
            e["sub"].as_u64().expect("sub") as u8,
        );
        let at = format!("{file} 0x{index:04X}:{sub:02X}");
        let ours = eds
            .od
            .get(index, sub)
            .unwrap_or_else(|| panic!("{at}: missing"));
        if compact.contains(&index) && !named.contains(&index) && sub > 0 {
            // the package: ParameterName, then ParameterName_k (hex); CiA 306 and lely:
            // ParameterName + k (decimal)
            let object = &eds.od.objects[&index];
            let theirs = if sub == 1 {
                object.clone()
            } else {
                format!("{object}_{sub:x}")
            };
            assert_eq!(e["name"], theirs.as_str(), "{at}: the package's name");
            assert_eq!(ours.name, format!("{object}{sub}"), "{at}: name");
        } else {
            assert_eq!(e["name"], ours.name.as_str(), "{at}: name");
        }
        assert_eq!(
            e["data_type"],
            u64::from(ours.data_type.0),
            "{at}: data type"
        );
        if sub == 0 && compact.contains(&index) {
            continue;
        }
        assert_eq!(e["access"], ours.access.as_str(), "{at}: access");
        assert_eq!(e["pdo_mappable"], ours.pdo_mappable, "{at}: PDO mapping");
        assert_eq!(
            e["default"],
            value_json(eds.defaults.get(&(index, sub))),
            "{at}: default"
        );
        if let Some((_, v)) = configured.iter().find(|(a, _)| *a == (index, sub)) {
            seen_configured += 1;
            assert_eq!(
                e["value"],
                Json::Null,
                "{at}: the package reads no value section"
            );
            assert_eq!(
                eds.parameter_values.get(&(index, sub)),
                Some(&Value::UInt(*v)),
                "{at}: [{index:04X}Value] {sub}"
            );
            assert_eq!(
                ours.value,
                Some(Value::UInt(*v)),
                "{at}: the configured value wins"
            );
        } else {
            assert_eq!(
                e["value"],
                value_json(eds.parameter_values.get(&(index, sub))),
                "{at}: value"
            );
        }
        let (lo, hi) = eds
            .limits
            .get(&(index, sub))
            .copied()
            .unwrap_or((None, None));
        let limit = |l: Option<i128>| l.map_or(Json::Null, |v| json!(v as i64));
        assert_eq!(e["min"], limit(lo), "{at}: LowLimit");
        assert_eq!(e["max"], limit(hi), "{at}: HighLimit");
        let (unit, factor) = eds
            .scaling
            .get(&(index, sub))
            .cloned()
            .unwrap_or((String::new(), 1.0));
        assert_eq!(e["unit"], unit.as_str(), "{at}: Unit");
        assert_eq!(e["factor"].as_f64(), Some(factor), "{at}: Factor");
    }

    // device information
    let d = &theirs["device"];
    let text_or_null = |v: &Option<String>| v.as_ref().map_or(Json::Null, |s| json!(s));
    let num_or_null = |v: Option<u64>| v.map_or(Json::Null, |n| json!(n));
    assert_eq!(
        d["vendor_name"],
        text_or_null(&eds.device.vendor_name),
        "{file}: vendor"
    );
    assert_eq!(
        d["product_name"],
        text_or_null(&eds.device.product_name),
        "{file}: product"
    );
    assert_eq!(
        d["order_code"],
        text_or_null(&eds.device.order_code),
        "{file}: order code"
    );
    assert_eq!(
        d["vendor_number"],
        num_or_null(eds.device.vendor_number),
        "{file}: vendor number"
    );
    assert_eq!(
        d["product_number"],
        num_or_null(eds.device.product_number),
        "{file}: product number"
    );
    assert_eq!(
        d["revision_number"],
        num_or_null(eds.device.revision_number),
        "{file}: revision"
    );

    assert_eq!(
        seen_configured,
        configured.len(),
        "{file}: configured values compared"
    );

    // TPDOs: the package lists disabled ones too; ours are the enabled ones
    let tpdos = pdo::tpdos(&eds.od, node).unwrap_or_else(|e| panic!("{file}: {e}"));
    let unread: Vec<u16> = theirs["unread_tpdos"]
        .as_object()
        .expect("unread_tpdos")
        .keys()
        .map(|n| n.parse().expect("number"))
        .collect();
    let enabled: Vec<&Json> = theirs["tpdos"]
        .as_array()
        .expect("tpdos")
        .iter()
        .filter(|t| t["enabled"] == true)
        .collect();
    let read: Vec<&pdo::Tpdo> = tpdos
        .iter()
        .filter(|p| !unread.contains(&p.number))
        .collect();
    assert_eq!(enabled.len(), read.len(), "{file}: enabled TPDOs");
    for (t, p) in enabled.iter().zip(read) {
        let at = format!("{file} TPDO{}", p.number);
        assert_eq!(t["number"], u64::from(p.number), "{at}: number");
        assert_eq!(t["cob_id"], u64::from(p.id), "{at}: COB-ID");
        assert_eq!(
            t["trans_type"],
            u64::from(p.transmission),
            "{at}: transmission type"
        );
        if p.transmission >= 254 {
            assert_eq!(
                t["event_timer"],
                u64::from(p.event_timer_ms),
                "{at}: event timer"
            );
        }
        let map: Vec<Json> = p
            .objects
            .iter()
            .map(|m| json!([m.index, m.sub, m.bits]))
            .collect();
        assert_eq!(t["map"], Json::Array(map), "{at}: mapping");
    }
    Compared {
        entries: entries.len(),
        tpdos,
        unread,
    }
}

#[test]
fn two_channel_eds_reads_as_the_canopen_package_reads_it() {
    let c = compare("pt-two-channel.eds", 5, &[]);
    // 34 entries, one enabled TPDO (TPDO2's COB-ID has bit 31 set)
    assert_eq!((c.entries, c.tpdos.len(), c.unread), (34, 1, vec![]));
}

#[test]
fn configured_dcf_reads_as_the_canopen_package_reads_it() {
    let c = compare("pt-real32.dcf", 6, &[]);
    assert!(c.entries > 20, "{}", c.entries);
    assert_eq!((c.tpdos.len(), c.unread), (1, vec![]));
}

#[test]
fn generated_dcf_with_value_sections_configures_its_tpdo() {
    // the values of the fixture's [1016Value], [1A00Value] and [6131Value] sections
    let configured = [
        ((0x1016, 2), 0x0001_01F4),
        ((0x1A00, 1), 0x6130_0120),
        ((0x1A00, 2), 0x6130_0220),
        ((0x6131, 1), 0x0622_0000),
        ((0x6131, 2), 0x0622_0000),
    ];
    let c = compare("pt-generated.dcf", 7, &configured);
    // 0x1000, 0x1001, 0x1017 (3); 0x1003: 0..=12 (13); 0x1016: 0..=2 (3);
    // 0x1800: 0, 1, 2, 5 (4); 0x1A00, 0x6130, 0x6131: 0..=2 (9)
    assert_eq!(c.entries, 32);
    // the package stops at 0x1A00:00 without a value, so TPDO1 is checked against the
    // fixture: COB-ID $NODEID+0x180 with node 7, type 0xFE, timer 5 ms, 0x6130:01 and
    // 0x6130:02 of 32 bits each
    assert_eq!(c.unread, vec![1]);
    let [t] = c.tpdos.as_slice() else {
        panic!("{} TPDOs", c.tpdos.len())
    };
    let map: Vec<(u16, u8, u8)> = t.objects.iter().map(|m| (m.index, m.sub, m.bits)).collect();
    assert_eq!(
        (t.number, t.id, t.transmission, t.event_timer_ms, map),
        (1, 0x187, 0xFE, 5, vec![(0x6130, 1, 32), (0x6130, 2, 32)])
    );
}

/// The decoder a stand of one node (`node`, `eds =` the fixture `file`) with one role
/// (`role` on the node's 0x6130:02, MPa) builds offline; and the merged DBC text.
fn offline_decoder(
    file: &str,
    node: u8,
    role: &str,
) -> Result<(hydrobench_acquire::decode::Decoder, String), Box<dyn std::error::Error>> {
    let stand = format!(
        "[stand]\nname = \"x\"\n[canopen]\n[[canopen.nodes]]\nid = {node}\neds = \"pt.dcf\"\n\
         [roles.{role}]\nnode = {node}\nobject = 0x6130\nsubindex = 2\nunit = \"MPa\"\n\
         valid = [0.0, 40.0]\n"
    );
    let dir = tempfile::tempdir()?;
    std::fs::copy(
        format!("{}/tests/data/eds/{file}", env!("CARGO_MANIFEST_DIR")),
        dir.path().join("pt.dcf"),
    )?;
    let stand = hydrobench_acquire::stand::StandConfig::from_toml_str(&stand)?;
    let config = stand.canopen.clone().ok_or("canopen")?;
    let eds = hydrobench_acquire::source::canopen::read_eds(&config, dir.path())?;
    let network = hydrobench_acquire::source::canopen::offline(&stand, eds)?;
    let decoder = hydrobench_acquire::decode::Decoder::new(&network.dbc, &stand)?;
    Ok((decoder, network.dbc))
}

/// The signals `decoder` decodes from one frame, by name.
fn decode(
    decoder: &hydrobench_acquire::decode::Decoder,
    id: u32,
    payload: &[u8],
) -> Vec<(String, f64)> {
    let frame = hydrobench_acquire::frame::Frame::data(0, 0, id, payload);
    let mut got = Vec::new();
    decoder.decode(&frame, &mut |s| {
        got.push((decoder.signal_name(&s).to_owned(), s.value))
    });
    got
}

#[test]
fn the_eds_mapping_decodes_through_the_decoder() -> Result<(), Box<dyn std::error::Error>> {
    // The DCF's TPDO1 on 0x190: 0x6130:02 REAL32 (MPa), 8 dummy bits, 0x6150:01 status,
    // 0x2002 INTEGER16 with the EDS's Factor 0.001 and Unit MPa.
    let (decoder, dbc) = offline_decoder("pt-real32.dcf", 6, "p_pump")?;
    let mut payload = 12.5f32.to_le_bytes().to_vec();
    payload.extend_from_slice(&[0xAA, 0x00]);
    payload.extend_from_slice(&(-1500i16).to_le_bytes());
    let got = decode(&decoder, 0x190, &payload);
    assert_eq!(got.len(), 3);
    assert_eq!(got[0], ("N6_6130_02".to_owned(), 12.5));
    assert_eq!(got[1], ("N6_6150_01".to_owned(), 0.0));
    assert_eq!(got[2].0, "N6_2002_00");
    assert!((got[2].1 - -1.5).abs() < 1e-12, "{got:?}");
    let signal = dbc
        .lines()
        .find(|l| l.contains("SG_ N6_2002_00"))
        .ok_or("signal")?;
    assert!(
        signal.contains("(0.001,0)") && signal.contains("\"MPa\""),
        "{signal}"
    );
    Ok(())
}

#[test]
fn generated_dcf_configures_the_stand() -> Result<(), Box<dyn std::error::Error>> {
    // the DCF's TPDO1 on 0x187 (node 7), configured in [1A00Value]: 0x6130:01 and :02
    let (decoder, _) = offline_decoder("pt-generated.dcf", 7, "p_rod")?;
    let mut payload = 3.25f32.to_le_bytes().to_vec();
    payload.extend_from_slice(&17.5f32.to_le_bytes());
    assert_eq!(
        decode(&decoder, 0x187, &payload),
        vec![
            ("N7_6130_01".to_owned(), 3.25),
            ("N7_6130_02".to_owned(), 17.5)
        ]
    );
    Ok(())
}

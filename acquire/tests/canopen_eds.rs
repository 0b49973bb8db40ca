//! Differential test of the EDS/DCF reader (`canopen::eds`) against the Python `canopen`
//! package 2.4 (tests/requirements.txt), the CANopen stack most labs script with: for each
//! file under tests/data/eds/ (written to cover VAR/ARRAY/RECORD objects, CompactSubObj
//! with a Name section, `$NODEID`, DCF ParameterValue, DummyUsage and a dummy mapping,
//! REAL32, strings, octet strings, signed hex limits, comments, CRLF), every entry's name,
//! data type, access, PDO-mapping flag, default, configured value and limits, the device
//! information, and every TPDO's COB-ID, transmission type, event timer and mapped
//! objects must equal the package's.
//!
//! One difference is by design: sub 0 of a CompactSubObj array is, per CiA 306 4.5.2.3,
//! read-only and holds the number of entries; the package leaves it read-write without a
//! value. Its name and type are compared, not its access and value.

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

/// Compares one file; returns the number of entries and TPDOs compared.
fn compare(file: &str, node: u8) -> (usize, usize) {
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

    // entries
    let entries = theirs["entries"].as_array().expect("entries");
    assert_eq!(
        entries.len(),
        eds.od.entries.len(),
        "{file}: number of entries"
    );
    for e in entries {
        let (index, sub) = (
            e["index"].as_u64().expect("index") as u16,
            e["sub"].as_u64().expect("sub") as u8,
        );
        let at = format!("{file} 0x{index:04X}:{sub:02X}");
        let ours = eds
            .od
            .get(index, sub)
            .unwrap_or_else(|| panic!("{at}: missing"));
        assert_eq!(e["name"], ours.name.as_str(), "{at}: name");
        assert_eq!(
            e["data_type"],
            u64::from(ours.data_type.0),
            "{at}: data type"
        );
        let compact_count = sub == 0
            && eds.object_types.get(&index) == Some(&ObjectType::Array)
            && text
                .lines()
                .any(|l| l.trim().eq_ignore_ascii_case(&format!("[{index:04X}name]")));
        if compact_count {
            continue;
        }
        assert_eq!(e["access"], ours.access.as_str(), "{at}: access");
        assert_eq!(e["pdo_mappable"], ours.pdo_mappable, "{at}: PDO mapping");
        assert_eq!(
            e["default"],
            value_json(eds.defaults.get(&(index, sub))),
            "{at}: default"
        );
        assert_eq!(
            e["value"],
            value_json(eds.parameter_values.get(&(index, sub))),
            "{at}: value"
        );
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

    // TPDOs: the package lists disabled ones too; ours are the enabled ones
    let tpdos = pdo::tpdos(&eds.od, node).unwrap_or_else(|e| panic!("{file}: {e}"));
    let enabled: Vec<&Json> = theirs["tpdos"]
        .as_array()
        .expect("tpdos")
        .iter()
        .filter(|t| t["enabled"] == true)
        .collect();
    assert_eq!(enabled.len(), tpdos.len(), "{file}: enabled TPDOs");
    for (t, p) in enabled.iter().zip(&tpdos) {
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
    (entries.len(), tpdos.len())
}

#[test]
fn two_channel_eds_reads_as_the_canopen_package_reads_it() {
    let (entries, tpdos) = compare("pt-two-channel.eds", 5);
    // 34 entries, one enabled TPDO (TPDO2's COB-ID has bit 31 set)
    assert_eq!((entries, tpdos), (34, 1));
}

#[test]
fn configured_dcf_reads_as_the_canopen_package_reads_it() {
    let (entries, tpdos) = compare("pt-real32.dcf", 6);
    assert!(entries > 20, "{entries}");
    assert_eq!(tpdos, 1);
}

#[test]
fn the_eds_mapping_decodes_through_the_decoder() -> Result<(), Box<dyn std::error::Error>> {
    // The DCF's TPDO1 on 0x190: 0x6130:02 REAL32 (MPa), 8 dummy bits, 0x6150:01 status,
    // 0x2002 INTEGER16 with the EDS's Factor 0.001 and Unit MPa.
    let dir = tempfile::tempdir()?;
    std::fs::copy(
        format!(
            "{}/tests/data/eds/pt-real32.dcf",
            env!("CARGO_MANIFEST_DIR")
        ),
        dir.path().join("pt.dcf"),
    )?;
    let stand = hydrobench_acquire::stand::StandConfig::from_toml_str(
        "[stand]\nname = \"x\"\n[canopen]\n[[canopen.nodes]]\nid = 6\neds = \"pt.dcf\"\n\
         [roles.p_pump]\nnode = 6\nobject = 0x6130\nsubindex = 2\nunit = \"MPa\"\nvalid = [0.0, 40.0]\n",
    )?;
    let config = stand.canopen.clone().ok_or("canopen")?;
    let eds = hydrobench_acquire::source::canopen::read_eds(&config, dir.path())?;
    let network = hydrobench_acquire::source::canopen::offline(&stand, eds)?;
    let decoder = hydrobench_acquire::decode::Decoder::new(&network.dbc, &stand)?;
    let mut payload = 12.5f32.to_le_bytes().to_vec();
    payload.extend_from_slice(&[0xAA, 0x00]);
    payload.extend_from_slice(&(-1500i16).to_le_bytes());
    let frame = hydrobench_acquire::frame::Frame::data(0, 0, 0x190, &payload);
    let mut got = Vec::new();
    decoder.decode(&frame, &mut |s| {
        got.push((decoder.signal_name(&s).to_owned(), s.value))
    });
    assert_eq!(got.len(), 3);
    assert_eq!(got[0], ("N6_6130_02".to_owned(), 12.5));
    assert_eq!(got[1], ("N6_6150_01".to_owned(), 0.0));
    assert_eq!(got[2].0, "N6_2002_00");
    assert!((got[2].1 - -1.5).abs() < 1e-12, "{got:?}");
    let signal = network
        .dbc
        .lines()
        .find(|l| l.contains("SG_ N6_2002_00"))
        .ok_or("signal")?;
    assert!(
        signal.contains("(0.001,0)") && signal.contains("\"MPa\""),
        "{signal}"
    );
    Ok(())
}

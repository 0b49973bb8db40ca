//! A recording decoded again (by `analyse`, through `Recording::decoder`) reads its frames
//! with the J1939 rule it was recorded with: the flags of every signal equal those of the
//! file's own decoded channels, and its `acquisition` counters.
//!
//! `tests/data/legacy/markers-143ba4b.mcap` was written by the recorder before stand.toml's
//! `[j1939]` section (commit 143ba4b, see that folder's README), which read J1939 markers on
//! every message; its stand.toml has no `[j1939]`. The 20 frames of `markers.log`:
//! - PressuresBoom `D430D43001C80000`: 12.5 / 12.5 MPa (raw 0x30D4 = 12500 x 0.001),
//!   SensorStatus 200; `12FE00FF02FE0000`: P_Piston top byte 0xFE (error), P_Rod 0xFF (not
//!   available), SensorStatus 0xFE; `00FF12FE03FF0000` the other way round.
//! - PressuresSupply (Motorola) `30D430D4…` valid, `FE00FF10…` error / not available.
//! - BoomAngle Phi (Motorola) 0x5A3C = 23100 x 0.01 - 180 = 51 deg; 0xFF01, 0xFE01 markers
//!   (read as numbers, 0xFE01 = 470.25 deg: outside the role's -10..100 deg).
//! - ValveCommand ValveMode (2 bits) 0, 2 (error), 3 (not available).
//! - ET1_OilCooler T_Oil 0x26A0 = 9888 x 0.03125 - 273 = 36 degC; 0xFE12, 0xFFFF markers.
//! - StandStatus page 0 T_Electronics 0x78 - 40 = 80 degC, 0xFE; page 1 Uptime 16 s,
//!   0x77000010 s, top byte 0xFF, 0xFE.
//!
//! The old recorder's figures (its summary line and the file's counters): 42 valid, 9 error,
//! 8 not available, 0 out of range.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use hydrobench_acquire::decode::SampleStatus;
use hydrobench_acquire::reader::Recording;
use hydrobench_acquire::sink::J1939_MARKERS_KEY;

const LEGACY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/legacy");

fn path(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// Statuses counted over the frames of `file` decoded again with `Recording::decoder`,
/// after checking every frame against the file's decoded message of the same log time:
/// the same signals flagged with the same status, the same valid values.
fn redecoded_as_recorded(file: &Path) -> (Recording, BTreeMap<&'static str, u64>) {
    let rec = Recording::open(file).expect("recording");
    assert_eq!(rec.damage, None);
    let decoder = rec.decoder().expect("the recording's decoder");
    // what the recorder wrote: (topic, log time) -> JSON
    let bytes = std::fs::read(file).expect("read");
    let mut recorded = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).expect("mcap") {
        let m = m.expect("message");
        if m.channel.topic.starts_with("/decoded/") {
            let json: serde_json::Value = serde_json::from_slice(&m.data).expect("json");
            recorded.insert((m.channel.topic.clone(), m.log_time), json);
        }
    }
    let mut counts = BTreeMap::new();
    for frame in &rec.frames {
        let mut samples = Vec::new();
        let index = decoder
            .decode(frame, &mut |s| samples.push(s))
            .expect("a known id");
        let topic = format!("/decoded/{}", decoder.messages()[usize::from(index)].name);
        let json = &recorded[&(topic.clone(), frame.t_ns)];
        let mut flagged = BTreeMap::new();
        for s in &samples {
            *counts.entry(s.status.as_str()).or_insert(0) += 1;
            let name = decoder.signal_name(s);
            if s.status == SampleStatus::Valid {
                let v = json[name].as_f64().expect("a recorded number");
                assert!(
                    (v - s.value).abs() <= 1e-12 * v.abs().max(1.0),
                    "{topic} {name} at {}: {} vs recorded {v}",
                    frame.t_ns,
                    s.value
                );
            } else {
                flagged.insert(name.to_owned(), s.status.as_str().to_owned());
            }
        }
        let recorded_flags: BTreeMap<String, String> = json
            .get("invalid")
            .and_then(|v| v.as_object())
            .map(|o| {
                o.iter()
                    .map(|(k, v)| (k.clone(), v.as_str().expect("a status").to_owned()))
                    .collect()
            })
            .unwrap_or_default();
        assert_eq!(flagged, recorded_flags, "{topic} at {}", frame.t_ns);
    }
    let acq = &rec.metadata["acquisition"];
    for status in ["valid", "error", "not_available", "out_of_range"] {
        let n: u64 = acq[&format!("values.{status}")].parse().expect("a count");
        assert_eq!(counts.get(status).copied().unwrap_or(0), n, "{status}");
    }
    (rec, counts)
}

#[test]
fn a_recording_from_before_the_j1939_section_decodes_as_it_was_recorded() {
    let file = Path::new(LEGACY).join("markers-143ba4b.mcap");
    let (rec, counts) = redecoded_as_recorded(&file);
    assert!(rec.recorded_with_markers_everywhere());
    let want = BTreeMap::from([("valid", 42), ("error", 9), ("not_available", 8)]);
    assert_eq!(counts, want);
}

#[test]
fn the_same_frames_recorded_today_keep_todays_rule_and_say_so() {
    let dir = tempfile::tempdir().expect("tempdir");
    let legacy = Path::new(LEGACY);
    let run = |stand: &Path, out: &Path| -> String {
        let o = common::bin()
            .args([
                "import",
                path(&legacy.join("markers.log")),
                "--stand",
                path(stand),
                "--out",
                path(out),
            ])
            .output()
            .expect("import");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    // The old stand.toml, no [j1939]: markers only on the DBC's J1939 messages (none in the
    // stand's DBC), so the recorder flags what lies outside the ranges, and says so.
    let old = dir.path().join("old.mcap");
    let err = run(&legacy.join("stand.toml"), &old);
    assert!(
        err.contains("no [j1939] section: J1939 markers (top byte 0xFE = error, 0xFF = not available) are not read on the roles' messages BoomAngle, PressuresBoom, PressuresSupply, ValveCommand, ET1_OilCooler"),
        "{err}"
    );
    let (rec, counts) = redecoded_as_recorded(&old);
    assert!(!rec.recorded_with_markers_everywhere());
    for c in rec
        .channels
        .iter()
        .filter(|c| c.topic.starts_with("/decoded/"))
    {
        assert_eq!(c.metadata[J1939_MARKERS_KEY], "false", "{}", c.topic);
    }
    // No markers: P_Piston 0xFE12 = 65.042 MPa and 0xFF00 = 65.28 MPa (> 40), P_Rod twice,
    // P_Accumulator 0xFE00, P_Pump 0xFF10 (4 pressure roles: 6 values), SensorStatus 254 and
    // 255 (DBC range 0..250), Phi 0xFF01 = 472.81 and 0xFE01 = 470.25 deg (> 100), T_Oil 0xFE12 = 1759.6 degC
    // and 0xFFFF = 1774.97 (> 100 and > the DBC's 1734.97), T_Electronics 0xFE = 214 degC (DBC
    // -40..210), Uptime 0xFF000010 and 0xFE000010 s (DBC 0..4211081215 = 0xFAFFFFFF):
    // 6 + 2 + 2 + 2 + 1 + 2 = 15 out of range; ValveMode 2 and 3 are valid (DBC 0..3).
    let want = BTreeMap::from([("valid", 44), ("out_of_range", 15)]);
    assert_eq!(counts, want);
    // The repo's stand.toml lists the six messages: markers on each, as recorded.
    let new = dir.path().join("new.mcap");
    let stand = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/stand.toml");
    let err = run(&stand, &new);
    assert!(!err.contains("warning"), "{err}");
    let (rec, counts) = redecoded_as_recorded(&new);
    for c in rec
        .channels
        .iter()
        .filter(|c| c.topic.starts_with("/decoded/"))
    {
        assert_eq!(c.metadata[J1939_MARKERS_KEY], "true", "{}", c.topic);
    }
    let want = BTreeMap::from([("valid", 42), ("error", 9), ("not_available", 8)]);
    assert_eq!(counts, want);
}

//! Differential test against cantools 45.1 (tests/requirements.txt), the decoder most labs
//! check their DBCs with: random payloads for every message of the DBCs under
//! `tests/data/` (each written to exercise one part of the DBC format: J1939 by
//! attribute, careless ranges, floats and doubles, extended / cascaded / several
//! multiplexors, `m<k>` without a multiplexor, long names as Vector CANdb++ writes them,
//! a multiplexor not marked `M`, a 29-bit id by bit 31, Windows-1252 text), decoded by
//! both. Every value must equal cantools', the same
//! signals must be present, a frame cantools refuses for its multiplexor value must carry
//! an `unknown_mux` flag, and each status must be the one `cantools_peer.py` derives
//! from the rules the DBC states.

mod common;

use hydrobench_model::noise::Rng;
use std::collections::BTreeMap;
use std::io::Write;
use std::process::{Command, Stdio};

use hydrobench_acquire::decode::{DbcEncoding, Decoder, SampleStatus, dbc_text, pgn};
use hydrobench_acquire::frame::Frame;
use hydrobench_acquire::stand::StandConfig;

const PAYLOADS_PER_MESSAGE: usize = 400;

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// What one DBC's comparison covered.
#[derive(Debug, Default)]
struct Covered {
    /// Values compared.
    values: usize,
    /// Frames cantools refused for their multiplexor value.
    refused: usize,
    /// Values per status.
    statuses: BTreeMap<&'static str, usize>,
}

/// Decodes `PAYLOADS_PER_MESSAGE` random payloads of every message of `file` with both
/// decoders and compares.
fn differential(file: &str, encoding: &str) -> Covered {
    let path = format!("{}/tests/data/{file}", env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(&path).expect("test DBC");
    let text = dbc_text(&bytes, DbcEncoding::Auto).expect("DBC text");
    let stand = StandConfig::from_toml_str("[stand]\nname = \"foreign\"\n").expect("no roles");
    let decoder = Decoder::new(&text, &stand).unwrap_or_else(|e| panic!("{file}: {e}"));
    // seeded: the same payloads on every run
    let mut rng = Rng::new(0x9E37_79B9_7F4A_7C15 ^ file.len() as u64);
    let mut frames = Vec::new();
    let mut cases = Vec::new();
    for (index, m) in decoder.messages().iter().enumerate() {
        for _ in 0..PAYLOADS_PER_MESSAGE {
            let mut payload = vec![0u8; usize::from(m.len)];
            for b in payload.iter_mut() {
                *b = rng.next_u64() as u8;
            }
            let mut id = m.id;
            if m.j1939 && m.extended {
                // another priority and source address, and for PDU1 another destination
                let r = rng.next_u64() as u32;
                let pdu1 = m.id >> 16 & 0xFF < 240;
                id = (r & 0x7) << 26 | (m.id & 0x03FF_FF00) | (r >> 8 & 0xFF);
                if pdu1 {
                    id = id & !0xFF00 | (r >> 16 & 0xFF) << 8;
                }
                assert_eq!(pgn(id), pgn(m.id));
            }
            let mut frame = if m.len > 8 {
                Frame::fd(1, 0, id, &payload)
            } else {
                Frame::data(1, 0, id, &payload)
            };
            frame.extended = m.extended;
            frames.push((index, frame));
            cases.push(serde_json::json!([m.name, hex(&payload)]));
        }
    }
    let job = serde_json::json!({"dbc": path, "encoding": encoding, "cases": cases});
    let mut child = Command::new(common::python())
        .arg(format!(
            "{}/tests/cantools_peer.py",
            env!("CARGO_MANIFEST_DIR")
        ))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(job.to_string().as_bytes())
        .expect("job");
    let out = child.wait_with_output().expect("cantools");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let peer: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).expect("peer JSON");
    assert_eq!(peer.len(), frames.len());
    let mut covered = Covered::default();
    for ((index, frame), want) in frames.iter().zip(&peer) {
        let m = &decoder.messages()[*index];
        let mut got: BTreeMap<String, (f64, SampleStatus)> = BTreeMap::new();
        let found = decoder.decode(frame, &mut |s| {
            got.insert(decoder.signal_name(&s).to_owned(), (s.value, s.status));
        });
        let what = format!(
            "{file} {} id 0x{:X} payload {}",
            m.name,
            frame.id,
            hex(frame.payload())
        );
        assert_eq!(
            found,
            Some(*index as u16),
            "{what}: matched another message"
        );
        if m.j1939 && m.extended {
            assert_eq!(
                decoder.source_address(*index as u16, frame),
                Some(frame.id as u8)
            );
        }
        if let Some(e) = want.get("error") {
            covered.refused += 1;
            assert!(
                got.values().any(|(_, s)| *s == SampleStatus::UnknownMux),
                "{what}: cantools says {e}, we flag no unknown multiplexor value: {got:?}"
            );
            continue;
        }
        let values = want["values"].as_object().expect("values");
        let status = want["status"].as_object().expect("status");
        let names: Vec<&String> = got.keys().collect();
        let want_names: Vec<&String> = values.keys().collect();
        assert_eq!(names, want_names, "{what}: other signals present");
        for (name, (value, s)) in &got {
            let v = &values[name];
            let same = match v.as_f64() {
                Some(w) => *value == w || (value - w).abs() <= 1e-12 * w.abs(),
                None => {
                    value.is_nan() == (v == "nan") && (value.is_nan() || v == &format!("{value}"))
                }
            };
            assert!(same, "{what}: {name} = {value}, cantools {v}");
            assert_eq!(
                s.as_str(),
                status[name].as_str().expect("status"),
                "{what}: {name} = {value}"
            );
            covered.values += 1;
            *covered.statuses.entry(s.as_str()).or_default() += 1;
        }
    }
    eprintln!("{file}: {covered:?}");
    covered
}

#[test]
fn foreign_dbc_decodes_as_cantools() {
    // careless ranges, a 2-bit enum and byte values 0xFE/0xFF that are no J1939 markers,
    // floats and doubles, m<k> without a multiplexor, long names, a 29-bit id by bit 31
    let c = differential("foreign.dbc", "utf-8");
    // 6 + 3 + 3 + 2 + 2 + 4 = 20 signals, none multiplexed: 20 values per payload
    assert_eq!((c.values, c.refused), (20 * PAYLOADS_PER_MESSAGE, 0));
    assert!(c.statuses["out_of_range"] > 1000, "{c:?}");
    assert!(!c.statuses.contains_key("not_available"), "{c:?}");
}

#[test]
fn extended_and_cascaded_multiplexing_decode_as_cantools() {
    // undefined multiplexor values: ExtMux 4, 6, 7 of 0..7 (3/8 of 400 = 150), Cascaded
    // Top 3 (1/4: 100), TwoMux MuxB 3 (1/4: 100): about 350 frames cantools refuses
    let c = differential("mux.dbc", "utf-8");
    assert!((300..=400).contains(&c.refused), "{c:?}");
    assert!(c.values > 3000, "{c:?}");
}

#[test]
fn j1939_messages_match_by_pgn_and_carry_markers() {
    // random priorities, source and destination addresses; 2-bit fields are markers half
    // of the time, 8/16/24-bit ones 2 in 256
    let c = differential("j1939.dbc", "utf-8");
    assert!(c.values > 5000, "{c:?}");
    assert!(
        c.statuses["error"] > 200 && c.statuses["not_available"] > 200,
        "{c:?}"
    );
}

#[test]
fn cp1252_dbc_decodes_as_cantools() {
    let c = differential("cp1252.dbc", "cp1252");
    assert_eq!(c.values, PAYLOADS_PER_MESSAGE);
    // the unit "\xB0/s" of the file is the degree sign U+00B0
    let bytes = std::fs::read(format!(
        "{}/tests/data/cp1252.dbc",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("cp1252.dbc");
    let text = dbc_text(&bytes, DbcEncoding::Auto).expect("Windows-1252");
    let stand = StandConfig::from_toml_str("[stand]\nname = \"x\"\n").expect("stand");
    let d = Decoder::new(&text, &stand).expect("DBC");
    assert_eq!(d.messages()[0].signals[0].unit, "\u{b0}/s");
}

#[test]
fn long_names_decode_as_cantools() {
    // 32-character SG_/BO_ names with SystemSignalLongSymbol/SystemMessageLongSymbol,
    // on 11- and 29-bit messages, a float, a VAL_ and multiplexed signals: cantools names
    // every one by its long name (the differential compares the names of each frame)
    let c = differential("longnames.dbc", "utf-8");
    // Page 3 selects nothing (1/4 of 400); 5 + 3 + 1 values per payload elsewhere, 2 or 3
    // in the paged message
    assert!((60..=140).contains(&c.refused), "{c:?}");
    assert!(c.values > 9 * PAYLOADS_PER_MESSAGE, "{c:?}");
    let d = decoder_of("longnames.dbc");
    let m = &d.messages()[0];
    assert_eq!(
        (m.name.as_str(), m.short_name.as_str()),
        (
            "HydraulicPressures_Boom_Cylinder_Measurements",
            "HydraulicPressures_Boom_Cylinder"
        )
    );
    let lower = &m.signals[1];
    assert_eq!(
        (lower.name.as_str(), lower.short_name.as_str()),
        (
            "Pressure_Piston_Side_Of_The_Boom_Cylinder_Lower",
            "Pressure_Piston_Side_Of_The_0000"
        )
    );
    let plain = &d.messages()[3].signals[0];
    assert_eq!(plain.name, plain.short_name);
    assert!(d.warnings().is_empty(), "{:?}", d.warnings());
    // stand.toml names the long ones; a short name is refused with the long one to use
    let text = std::fs::read_to_string(format!(
        "{}/tests/data/longnames.dbc",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("longnames.dbc");
    let role = |message: &str, signal: &str| {
        let toml = format!(
            "[stand]\nname = \"x\"\n[roles.p_piston]\nmessage = \"{message}\"\nsignal = \"{signal}\"\nunit = \"MPa\"\nvalid = [0.0, 40.0]\n"
        );
        Decoder::new(&text, &StandConfig::from_toml_str(&toml).expect("stand"))
    };
    let d = role(
        "HydraulicPressures_Boom_Cylinder_Measurements",
        "Pressure_Piston_Side_Of_The_Boom_Cylinder_Lower",
    )
    .expect("long names");
    assert_eq!(
        d.messages()[0].signals[1].role.map(|r| r.key()),
        Some("p_piston")
    );
    let e = role(
        "HydraulicPressures_Boom_Cylinder",
        "Pressure_Piston_Side_Of_The_0000",
    )
    .expect_err("short message name");
    assert!(
        e.to_string().contains("message \"HydraulicPressures_Boom_Cylinder\" is not in the DBC (that is the DBC's short name; stand.toml names it by its long name \"HydraulicPressures_Boom_Cylinder_Measurements\")"),
        "{e}"
    );
    let e = role(
        "HydraulicPressures_Boom_Cylinder_Measurements",
        "Pressure_Piston_Side_Of_The_0000",
    )
    .expect_err("short signal name");
    assert!(
        e.to_string().contains("(that is the DBC's short name; stand.toml names it by its long name \"Pressure_Piston_Side_Of_The_Boom_Cylinder_Lower\")"),
        "{e}"
    );
}

#[test]
fn signals_under_a_multiplexor_not_marked_m_are_skipped_as_cantools_skips_them() {
    // the differential holds the present signals equal: Orphan, Ghost, Deep and DeepChild
    // never appear in cantools' decoding, nor in ours
    let c = differential("unmarked_mux.dbc", "utf-8");
    // refused: MuxA 2 or 3 (Ghost, skipped, was their only layout), MuxA 1 with MuxB 0:
    // 9/16 of 400 = 225; values: MuxA 0 gives 4, MuxA 1 with MuxB 1..3 gives 5, Other 1:
    // 100 * 4 + 75 * 5 + 400 = 1175
    assert!((180..=270).contains(&c.refused), "{c:?}");
    assert!((1050..=1300).contains(&c.values), "{c:?}");
    let d = decoder_of("unmarked_mux.dbc");
    let names: Vec<&str> = d.messages()[0]
        .signals
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    assert_eq!(names, ["MuxA", "MuxB", "NotMux", "A0", "B1", "Plain"]);
    assert_eq!(
        d.warnings(),
        [
            "signal TwoLevels.Orphan (id 0x64): its multiplexor NotMux (SG_MUL_VAL_) is not marked M; the signal is never decoded (as cantools)",
            "signal TwoLevels.Ghost (id 0x64): SG_MUL_VAL_ names multiplexor Nowhere, which the message does not have; the signal is never decoded (as cantools)",
            "signal TwoLevels.Deep (id 0x64): its multiplexor NotMux (SG_MUL_VAL_) is not marked M; the signal is never decoded (as cantools)",
            "signal TwoLevels.DeepChild (id 0x64): its multiplexor Deep is never decoded; the signal is never decoded (as cantools)",
        ]
    );
}

#[test]
fn multiplexed_signals_under_a_long_named_multiplexor_decode_as_vectors_tools() {
    // cantools 45.1 looks the multiplexor up by its long name while its signals name the
    // SG_ one, so it never decodes them (a cantools bug); CANdb++ and CANalyzer decode
    // them, and so do we
    let dbc = "VERSION \"\"\n\nBS_:\n\nBU_: ECU\n\nBO_ 100 M1: 8 ECU\n SG_ Sel M : 0|8@1+ (1,0) [0|255] \"\" ECU\n SG_ A m0 : 8|8@1+ (1,0) [0|255] \"\" ECU\n SG_ B m1 : 8|8@1+ (2,0) [0|510] \"\" ECU\n\nBA_DEF_ SG_ \"SystemSignalLongSymbol\" STRING ;\nBA_DEF_DEF_ \"SystemSignalLongSymbol\" \"\";\nBA_ \"SystemSignalLongSymbol\" SG_ 100 Sel \"Selector_Of_The_Page_With_A_Long_Name\";\n";
    let stand = StandConfig::from_toml_str("[stand]\nname = \"x\"\n").expect("stand");
    let d = Decoder::new(dbc, &stand).expect("DBC");
    let mut got = Vec::new();
    d.decode(
        &Frame::data(1, 0, 100, &[1, 21, 0, 0, 0, 0, 0, 0]),
        &mut |s| {
            got.push((d.signal_name(&s).to_owned(), s.value));
        },
    );
    // Sel = 1 selects B: raw 21 * 2
    assert_eq!(
        got,
        [
            ("Selector_Of_The_Page_With_A_Long_Name".to_owned(), 1.0),
            ("B".to_owned(), 42.0)
        ]
    );
}

fn decoder_of(file: &str) -> Decoder {
    let bytes = std::fs::read(format!("{}/tests/data/{file}", env!("CARGO_MANIFEST_DIR")))
        .expect("test DBC");
    let text = dbc_text(&bytes, DbcEncoding::Auto).expect("DBC text");
    let stand = StandConfig::from_toml_str("[stand]\nname = \"x\"\n").expect("stand");
    Decoder::new(&text, &stand).expect("DBC")
}

//! Decoding of the stand's DBC against payloads computed by hand (arithmetic in comments).

use hydrobench_can::decode::{DbcEncoding, Decoder, Sample, SampleStatus, dbc_text};
use hydrobench_can::frame::Frame;
use hydrobench_can::stand::{Role, StandConfig};

fn decoder() -> Decoder {
    let stand = StandConfig::from_toml_str(hydrobench_can::STAND_TOML).expect("repo stand.toml");
    Decoder::new(hydrobench_can::STAND_DBC, &stand).expect("repo stand.dbc")
}

fn decode(d: &Decoder, frame: &Frame) -> Vec<(String, f64, SampleStatus, Option<Role>)> {
    let mut out: Vec<Sample> = Vec::new();
    d.decode(frame, &mut |s| out.push(s)).expect("known id");
    out.iter()
        .map(|s| (d.signal_name(s).to_owned(), s.value, s.status, s.role))
        .collect()
}

fn get(v: &[(String, f64, SampleStatus, Option<Role>)], name: &str) -> (f64, SampleStatus) {
    let (_, x, s, _) = v
        .iter()
        .find(|(n, ..)| n == name)
        .unwrap_or_else(|| panic!("{name} not decoded"));
    (*x, *s)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn little_endian_unsigned_pressures() {
    // P_Piston 0|16@1+ (0.001,0): 12.345 MPa = raw 12345 = 0x3039 -> bytes 39 30
    // P_Rod 16|16@1+: 0.5 MPa = raw 500 = 0x01F4 -> bytes F4 01
    // Counter 32|4@1+ = 7 (byte 4 = 0x07), SensorStatus 40|8@1+ = 0x0F
    let v = decode(
        &decoder(),
        &Frame::data(5, 0, 0x101, &[0x39, 0x30, 0xF4, 0x01, 0x07, 0x0F, 0, 0]),
    );
    let (p, s) = get(&v, "P_Piston");
    assert!(close(p, 12.345) && s == SampleStatus::Valid, "{p} {s:?}");
    assert!(close(get(&v, "P_Rod").0, 0.5));
    assert_eq!(get(&v, "Counter").0, 7.0);
    assert_eq!(get(&v, "SensorStatus").0, 15.0);
    assert_eq!(
        v.iter().find(|x| x.0 == "P_Piston").and_then(|x| x.3),
        Some(Role::PPiston)
    );
}

#[test]
fn big_endian_motorola_pressures() {
    // P_Accumulator 7|16@0+: bytes 0,1 MSB first: 20.000 MPa = 20000 = 0x4E20 -> 4E 20
    // P_Pump 23|16@0+: bytes 2,3: 31.5 MPa = 31500 = 0x7B0C -> 7B 0C
    // Counter 35|4@0+: MSB bit 35 = byte 4 bit 3 -> low nibble of byte 4 = 0xA = 10
    let v = decode(
        &decoder(),
        &Frame::data(5, 0, 0x102, &[0x4E, 0x20, 0x7B, 0x0C, 0x0A, 0, 0, 0]),
    );
    assert!(close(get(&v, "P_Accumulator").0, 20.0));
    assert!(close(get(&v, "P_Pump").0, 31.5));
    assert_eq!(get(&v, "Counter").0, 10.0);
}

#[test]
fn angle_offset_degrees_to_radians_and_signed_rate() {
    // Phi 7|16@0+ (0.01,-180): 45 deg = (45 + 180) / 0.01 = 22500 = 0x57E4 -> 57 E4;
    // delivered in rad: 45 * pi / 180 = pi / 4 = 0.7853981633974483
    // PhiRate 16|16@1- (0.01,0): -12.5 deg/s = -1250 = 65536 - 1250 = 64286 = 0xFB1E -> 1E FB
    let v = decode(
        &decoder(),
        &Frame::data(5, 0, 0x120, &[0x57, 0xE4, 0x1E, 0xFB]),
    );
    let (phi, s) = get(&v, "Phi");
    assert!(
        close(phi, std::f64::consts::FRAC_PI_4) && s == SampleStatus::Valid,
        "{phi}"
    );
    assert!(close(get(&v, "PhiRate").0, -12.5));
}

#[test]
fn signed_valve_command_and_two_bit_mode() {
    // Valve 0|16@1- (0.01,0): -100 % = -10000 = 65536 - 10000 = 55536 = 0xD8F0 -> F0 D8
    // ValveMode 16|2@1+ = 2 -> J1939 2-bit "error"
    let v = decode(&decoder(), &Frame::data(5, 0, 0x130, &[0xF0, 0xD8, 0x02]));
    let (valve, s) = get(&v, "Valve");
    assert!(
        close(valve, -100.0) && s == SampleStatus::Valid,
        "{valve} {s:?}"
    );
    assert_eq!(get(&v, "ValveMode").1, SampleStatus::Error);
    // +100.01 % = 10001 = 0x2711 -> 11 27: outside the valid range [-100, 100]
    let v = decode(&decoder(), &Frame::data(5, 0, 0x130, &[0x11, 0x27, 0x01]));
    assert_eq!(get(&v, "Valve").1, SampleStatus::OutOfRange);
    assert_eq!(get(&v, "ValveMode"), (1.0, SampleStatus::Valid));
}

#[test]
fn extended_id_oil_temperature() {
    // T_Oil 16|16@1+ (0.03125,-273) in 0x18FEEE00 (29-bit): 50 degC = (50 + 273) / 0.03125
    // = 10336 = 0x2860 -> bytes 2,3 = 60 28
    let mut f = Frame::data(5, 0, 0x18FE_EE00, &[0, 0, 0x60, 0x28, 0, 0, 0, 0]);
    assert!(f.extended);
    let v = decode(&decoder(), &f);
    assert!(close(get(&v, "T_Oil").0, 50.0));
    // the same id as an 11-bit frame is not the message
    f.extended = false;
    f.id = 0x600;
    assert!(decoder().decode(&f, &mut |_| {}).is_none());
}

#[test]
fn j1939_error_and_not_available_are_flagged() {
    // P_Piston raw 0xFE12 (top byte FE) = error; P_Rod raw 0xFFFF = not available
    let v = decode(
        &decoder(),
        &Frame::data(5, 0, 0x101, &[0x12, 0xFE, 0xFF, 0xFF, 0, 0, 0, 0]),
    );
    assert_eq!(get(&v, "P_Piston").1, SampleStatus::Error);
    assert_eq!(get(&v, "P_Rod").1, SampleStatus::NotAvailable);
    // T_Oil raw 0xFF00 -> not available
    let v = decode(
        &decoder(),
        &Frame::data(5, 0, 0x18FE_EE00, &[0, 0, 0x00, 0xFF, 0, 0, 0, 0]),
    );
    assert_eq!(get(&v, "T_Oil").1, SampleStatus::NotAvailable);
}

#[test]
fn out_of_range_pressure_is_flagged() {
    // 45.000 MPa = 45000 = 0xAFC8 -> C8 AF, above the valid 40 MPa; 40.000 = 0x9C40 is inside
    let v = decode(
        &decoder(),
        &Frame::data(5, 0, 0x101, &[0xC8, 0xAF, 0x40, 0x9C, 0, 0, 0, 0]),
    );
    assert_eq!(get(&v, "P_Piston"), (45.0, SampleStatus::OutOfRange));
    assert_eq!(get(&v, "P_Rod").1, SampleStatus::Valid);
}

#[test]
fn multiplexed_status_pages() {
    let d = decoder();
    // page 0: Fault_Piston (bit 8) and Fault_Accumulator (bit 10) set -> byte 1 = 0b101 = 0x05;
    // T_Electronics 16|8 (1,-40): raw 0x5A = 90 -> 50 degC
    let v = decode(
        &d,
        &Frame::data(5, 0, 0x140, &[0x00, 0x05, 0x5A, 0, 0, 0, 0, 0]),
    );
    assert_eq!(get(&v, "Fault_Piston").0, 1.0);
    assert_eq!(get(&v, "Fault_Rod").0, 0.0);
    assert_eq!(get(&v, "Fault_Accumulator").0, 1.0);
    assert_eq!(get(&v, "T_Electronics").0, 50.0);
    assert!(v.iter().all(|x| x.0 != "SupplyVoltage"));
    // page 1: SupplyVoltage 8|16 (0.05): 24.0 V = 480 = 0x01E0 -> E0 01; Uptime 24|32 = 3600 = 0x0E10
    let v = decode(
        &d,
        &Frame::data(5, 0, 0x140, &[0x01, 0xE0, 0x01, 0x10, 0x0E, 0, 0, 0]),
    );
    assert!(close(get(&v, "SupplyVoltage").0, 24.0));
    assert_eq!(get(&v, "Uptime").0, 3600.0);
    assert!(v.iter().all(|x| !x.0.starts_with("Fault")));
    assert_eq!(v.len(), 3, "StatusPage + 2 page-1 signals: {v:?}");
}

#[test]
fn short_frame_flags_missing_signals() {
    // 2 bytes: P_Piston (bytes 0..2) fits; P_Rod, Counter, SensorStatus do not
    let v = decode(&decoder(), &Frame::data(5, 0, 0x101, &[0x39, 0x30]));
    assert!(close(get(&v, "P_Piston").0, 12.345));
    let (x, s) = get(&v, "P_Rod");
    assert!(x.is_nan() && s == SampleStatus::Error);
}

#[test]
fn bad_dbc_and_mismatched_unit_are_errors() {
    let stand = StandConfig::from_toml_str(hydrobench_can::STAND_TOML).expect("stand");
    let e = Decoder::new(
        "BO_ 257 Broken: 8 X\n SG_ P : 0|16@1+ (0.001,0 [0|1] \"MPa\" Y\n",
        &stand,
    )
    .expect_err("bad DBC");
    // the parser's message is the error's source: the chain as the binaries print it
    let e = format!("{:#}", anyhow::Error::from(e));
    assert!(e.starts_with("DBC:"), "{e}");
    let dbc = hydrobench_can::STAND_DBC.replace(
        "(0.01,-180) [-180|462.55] \"deg\"",
        "(0.01,-180) [-180|462.55] \"rad\"",
    );
    let e = Decoder::new(&dbc, &stand).expect_err("unit mismatch");
    assert!(e.to_string().contains("stand.toml says \"deg\""), "{e}");
}

#[test]
fn stand_oil_temperature_matches_by_pgn_from_any_source() {
    // stand.toml lists ET1_OilCooler under [j1939]: PGN 65262 (0xFEEE) at priority 3 from
    // source address 0x42 is the same message; the sender is reported with it
    let d = decoder();
    let frame = Frame::data(5, 0, 0x0CFE_EE42, &[0, 0, 0x20, 0x25, 0, 0, 0, 0]);
    // T_Oil 16|16@1+ (0.03125,-273): raw 0x2520 = 9504 -> 297 - 273 = 24 degC
    let v = decode(&d, &frame);
    assert!(close(get(&v, "T_Oil").0, 24.0));
    let index = d.message_index(frame.id, true).expect("ET1 by PGN");
    assert_eq!(d.source_address(index, &frame), Some(0x42));
    // a standard-id message is matched exactly and has no source address
    let boom = Frame::data(5, 0, 0x101, &[0; 8]);
    assert_eq!(
        d.source_address(d.message_index(0x101, false).expect("0x101"), &boom),
        None
    );
}

#[test]
fn address_claim_is_recognised_on_a_j1939_dbc() {
    // J1939-81 Address Claimed: PGN 60928 = 0xEE00 (PDU1, destination 0xFF global), source
    // 0x80; NAME little-endian in bytes 0..8
    let d = decoder();
    let frame = Frame::data(5, 0, 0x18EE_FF80, &[1, 2, 3, 4, 5, 6, 7, 0x80]);
    let claim = d.address_claim(&frame).expect("address claim");
    assert_eq!(claim.source_address, 0x80);
    assert_eq!(claim.name, 0x8007_0605_0403_0201);
    // not on a DBC without J1939 messages
    let stand = StandConfig::from_toml_str("[stand]\nname = \"x\"\n").expect("stand");
    let plain = Decoder::new("BO_ 1 M: 8 X\n SG_ S : 0|8@1+ (1,0) [0|1] \"\" Y\n", &stand)
        .expect("plain DBC");
    assert_eq!(plain.address_claim(&frame), None);
}

#[test]
fn standard_id_above_0x7ff_is_refused_naming_the_line() {
    // 0x10630001 = 274923521 without bit 31: can-dbc would keep 16 bits (id 0x0001)
    let stand = StandConfig::from_toml_str("[stand]\nname = \"x\"\n").expect("stand");
    let text = "VERSION \"\"\n\nBO_ 1 Ok: 8 X\n SG_ S : 0|8@1+ (1,0) [0|1] \"\" Y\n\nBO_ 274923521 Vendor: 8 X\n SG_ T : 0|8@1+ (1,0) [0|1] \"\" Y\n";
    let e = Decoder::new(text, &stand)
        .expect_err("id above 0x7FF")
        .to_string();
    assert!(
        e.contains("line 6") && e.contains("0x10630001") && e.contains("bit 31"),
        "{e}"
    );
    // with bit 31 (2422407169 = 0x90630001) it is the 29-bit id 0x10630001
    let d = Decoder::new(&text.replace("274923521", "2422407169"), &stand).expect("29-bit");
    assert_eq!(d.message_index(0x1063_0001, true), Some(1));
    assert_eq!(d.message_index(0x001, false), Some(0));
}

#[test]
fn dbc_text_reads_utf8_and_cp1252() {
    // cp1252 0xB0 = U+00B0 DEGREE SIGN, 0x80 = U+20AC EURO SIGN; 0x81 is undefined
    let cp = b"CM_ \"\xb0/s \x80\";\n";
    assert_eq!(
        dbc_text(cp, DbcEncoding::Auto).expect("cp1252"),
        "CM_ \"\u{b0}/s \u{20ac}\";\n"
    );
    let utf8 = "CM_ \"\u{b0}/s\";\n";
    assert_eq!(
        dbc_text(utf8.as_bytes(), DbcEncoding::Auto).expect("utf-8"),
        utf8
    );
    let e = dbc_text(b"x\ny\n\x81", DbcEncoding::Cp1252).expect_err("0x81");
    assert!(e.to_string().contains("line 3"), "{e}");
    let e = dbc_text(cp, DbcEncoding::Utf8).expect_err("not UTF-8");
    assert!(e.to_string().contains("line 1"), "{e}");
}

#[test]
fn decode_roles_gives_the_role_samples_of_decode() {
    // every message of the stand's DBC (StandStatus on its pages 0, 1 and an unknown 2),
    // payloads from xorshift64: decode_roles must give exactly decode's samples that carry
    // a role, in order, and the same message index (or None) for every frame
    let stand = StandConfig::from_toml_str(hydrobench_can::STAND_TOML).expect("stand");
    let d = Decoder::new(hydrobench_can::STAND_DBC, &stand).expect("DBC");
    let mut x = 0x2545_F491_4F6C_DD1Du64;
    let mut roles = 0;
    for k in 0..20_000u64 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let m = &d.messages()[(k % d.messages().len() as u64) as usize];
        let mut payload = x.to_le_bytes();
        if m.multiplexor().is_some() {
            payload[0] = (k % 3) as u8;
        }
        let mut frame = Frame::data(k, 0, m.id, &payload[..usize::from(m.len)]);
        frame.extended = m.extended;
        let (mut all, mut only) = (Vec::new(), Vec::new());
        let a = d.decode(&frame, &mut |s| all.push(s));
        let b = d.decode_roles(&frame, &mut |s| only.push(s));
        assert_eq!(a, b);
        all.retain(|s| s.role.is_some());
        // NaN != NaN: compare the bits
        let bits = |v: &[Sample]| -> Vec<_> {
            v.iter()
                .map(|s| (s.signal, s.role, s.raw, s.value.to_bits(), s.status))
                .collect()
        };
        assert_eq!(bits(&all), bits(&only), "{frame:?}");
        roles += only.len();
    }
    assert!(roles > 20_000, "{roles} role samples");
}

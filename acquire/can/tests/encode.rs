//! The encoder against the decoder (every signal of data/stand.dbc) and against payloads
//! computed by hand (arithmetic in comments).

use hydrobench_can::decode::{Decoder, MessageInfo, Mux, SampleStatus, SignalInfo};
use hydrobench_can::encode::{self, Marker};
use hydrobench_can::frame::Frame;
use hydrobench_can::stand::StandConfig;

fn decoder() -> Decoder {
    let stand = StandConfig::from_toml_str(hydrobench_can::STAND_TOML).expect("repo stand.toml");
    Decoder::new(hydrobench_can::STAND_DBC, &stand).expect("repo stand.dbc")
}

fn message<'a>(d: &'a Decoder, name: &str) -> &'a MessageInfo {
    d.messages()
        .iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("message {name}"))
}

fn signal<'a>(m: &'a MessageInfo, name: &str) -> &'a SignalInfo {
    m.signals
        .iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("signal {name}"))
}

fn frame(m: &MessageInfo, data: &[u8; 64]) -> Frame {
    let mut f = Frame::data(0, 0, m.id, &data[..usize::from(m.len)]);
    f.extended = m.extended;
    f
}

/// The physical values (in the signal's unit) that raw `lo` and `hi` stand for.
fn physical_range(s: &SignalInfo) -> (f64, f64) {
    let (lo, hi) = encode::raw_range(s);
    let p = |r: i128| (r as f64 * s.factor + s.offset) * s.to_column;
    (p(lo), p(hi))
}

#[test]
fn encode_then_decode_gives_every_signal_back_within_half_a_factor() {
    let d = decoder();
    let mut x = 0x0123_4567_89AB_CDEFu64;
    let mut uniform = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut checked = 0;
    for m in d.messages() {
        let pages: Vec<Option<u64>> = {
            let mut p: Vec<u64> = m
                .signals
                .iter()
                .filter_map(|s| match s.mux {
                    Mux::Multiplexed(v) => Some(v),
                    _ => None,
                })
                .collect();
            p.sort_unstable();
            p.dedup();
            if p.is_empty() {
                vec![None]
            } else {
                p.into_iter().map(Some).collect()
            }
        };
        for page in pages {
            for _ in 0..500 {
                let mut data = [0u8; 64];
                let mut wanted = Vec::new();
                for s in &m.signals {
                    let value = match (s.mux, page) {
                        (Mux::Multiplexor, Some(p)) => p as f64,
                        (Mux::Multiplexed(v), p) if Some(v) != p => continue,
                        _ => {
                            let (lo, hi) = physical_range(s);
                            lo + uniform() * (hi - lo)
                        }
                    };
                    encode::encode_signal(&mut data, m.len, s, value).expect("fits");
                    wanted.push((s.name.clone(), value, s.factor * s.to_column));
                }
                let mut got = Vec::new();
                d.decode(&frame(m, &data), &mut |s| got.push(s));
                assert_eq!(got.len(), wanted.len(), "{}: signals decoded", m.name);
                for (sample, (name, value, q)) in got.iter().zip(&wanted) {
                    assert_eq!(d.signal_name(sample), name);
                    assert!(
                        (sample.value - value).abs() <= q.abs() / 2.0 * (1.0 + 1e-9),
                        "{}.{name}: encoded {value}, decoded {} (factor {q})",
                        m.name,
                        sample.value
                    );
                    assert_ne!(
                        sample.status,
                        SampleStatus::Error,
                        "{}.{name} = {value} reads back as a J1939 error marker",
                        m.name
                    );
                    assert_ne!(sample.status, SampleStatus::NotAvailable);
                    checked += 1;
                }
            }
        }
    }
    // 6 messages; StandStatus twice (2 pages): 4 + 3 + 2 + 2 + 1 + (7 + 3) signals per round
    assert_eq!(checked, 500 * (4 + 3 + 2 + 2 + 1 + 7 + 3));
}

#[test]
fn hand_computed_payloads() {
    let d = decoder();
    // PressuresBoom: P_Piston 12.345 MPa -> 12345 = 0x3039 (LE: 39 30); P_Rod 0.5 -> 500 =
    // 0x01F4 (F4 01); Counter 32|4 = 7 -> byte 4 = 07; SensorStatus 40|8 = 15 -> byte 5 = 0F.
    let m = message(&d, "PressuresBoom");
    let mut data = [0u8; 64];
    for (name, v) in [
        ("P_Piston", 12.345),
        ("P_Rod", 0.5),
        ("Counter", 7.0),
        ("SensorStatus", 15.0),
    ] {
        encode::encode_signal(&mut data, m.len, signal(m, name), v).expect("fits");
    }
    assert_eq!(&data[..8], &[0x39, 0x30, 0xF4, 0x01, 0x07, 0x0F, 0, 0]);

    // PressuresSupply, Motorola: P_Accumulator 7|16@0+ 12.0 MPa = 12000 = 0x2EE0 -> 2E E0;
    // P_Pump 23|16@0+ 31.5 = 31500 = 0x7B0C -> 7B 0C; Counter 35|4@0+ = 10 -> byte 4 = 0A.
    let m = message(&d, "PressuresSupply");
    let mut data = [0u8; 64];
    for (name, v) in [("P_Accumulator", 12.0), ("P_Pump", 31.5), ("Counter", 10.0)] {
        encode::encode_signal(&mut data, m.len, signal(m, name), v).expect("fits");
    }
    assert_eq!(&data[..8], &[0x2E, 0xE0, 0x7B, 0x0C, 0x0A, 0, 0, 0]);

    // BoomAngle: Phi 30 deg = 0.5235987755982988 rad -> (30 + 180) / 0.01 = 21000 = 0x5208
    // Motorola -> 52 08; PhiRate 16|16@1- -12.5 deg/s -> -1250 = 0xFB1E (LE: 1E FB).
    let m = message(&d, "BoomAngle");
    let mut data = [0u8; 64];
    encode::encode_signal(&mut data, m.len, signal(m, "Phi"), 30f64.to_radians());
    encode::encode_signal(&mut data, m.len, signal(m, "PhiRate"), -12.5);
    assert_eq!(&data[..4], &[0x52, 0x08, 0x1E, 0xFB]);

    // ValveCommand: Valve 0|16@1- -50 % -> -5000 = 0xEC78 (LE: 78 EC); ValveMode 16|2 = 1.
    let m = message(&d, "ValveCommand");
    let mut data = [0u8; 64];
    encode::encode_signal(&mut data, m.len, signal(m, "Valve"), -50.0);
    encode::encode_signal(&mut data, m.len, signal(m, "ValveMode"), 1.0);
    assert_eq!(&data[..3], &[0x78, 0xEC, 0x01]);

    // ET1_OilCooler (29-bit 0x18FEEE00): T_Oil 16|16@1+ (0.03125,-273): 40 degC ->
    // (40 + 273) / 0.03125 = 10016 = 0x2720 -> bytes 2, 3 = 20 27.
    let m = message(&d, "ET1_OilCooler");
    assert!(m.extended && m.id == 0x18FE_EE00);
    let mut data = [0u8; 64];
    encode::encode_signal(&mut data, m.len, signal(m, "T_Oil"), 40.0);
    assert_eq!(&data[..8], &[0, 0, 0x20, 0x27, 0, 0, 0, 0]);

    // StandStatus page 1: StatusPage = 1; SupplyVoltage 8|16 (0.05) 24 V = 480 = 0x01E0
    // (E0 01); Uptime 24|32 = 3600 s = 0x00000E10 (10 0E 00 00).
    let m = message(&d, "StandStatus");
    let mut data = [0u8; 64];
    encode::encode_signal(&mut data, m.len, signal(m, "StatusPage"), 1.0);
    encode::encode_signal(&mut data, m.len, signal(m, "SupplyVoltage"), 24.0);
    encode::encode_signal(&mut data, m.len, signal(m, "Uptime"), 3600.0);
    assert_eq!(&data[..8], &[0x01, 0xE0, 0x01, 0x10, 0x0E, 0, 0, 0]);
}

#[test]
fn values_are_quantised_and_clamped_to_what_the_signal_can_carry() {
    let d = decoder();
    let m = message(&d, "PressuresBoom");
    let p = signal(m, "P_Piston");
    // 12.3456 MPa rounds to 12346 (factor 0.001); 12.3454 to 12345
    assert_eq!(encode::raw_for(p, 12.3456), 12346);
    assert_eq!(encode::raw_for(p, 12.3454), 12345);
    // negative pressures (noise around 0) clamp to raw 0
    assert_eq!(encode::raw_for(p, -0.3), 0);
    // above the J1939 valid range: 0xFAFF = 64255 (64.255 MPa, the DBC max), never 0xFE..
    assert_eq!(encode::raw_for(p, 100.0), 0xFAFF);
    // signed: Valve -200 % clamps to -32768 = 0x8000
    let v = signal(message(&d, "ValveCommand"), "Valve");
    assert_eq!(encode::raw_for(v, -1000.0), 0x8000);
    assert_eq!(encode::raw_for(v, 1000.0), 0x7FFF);
    // Phi: -200 deg is below the offset -180 deg -> raw 0
    let phi = signal(message(&d, "BoomAngle"), "Phi");
    assert_eq!(encode::raw_for(phi, (-200f64).to_radians()), 0);
    // NaN is sent as not available
    assert_eq!(encode::raw_for(p, f64::NAN), 0xFFFF);
}

#[test]
fn injected_j1939_markers_decode_as_error_and_not_available() {
    let d = decoder();
    let m = message(&d, "PressuresBoom");
    let p = signal(m, "P_Piston");
    assert_eq!(encode::marker_raw(p, Marker::Error), Some(0xFE00));
    assert_eq!(encode::marker_raw(p, Marker::NotAvailable), Some(0xFFFF));
    let mode = signal(message(&d, "ValveCommand"), "ValveMode");
    assert_eq!(encode::marker_raw(mode, Marker::Error), Some(2));
    // signed and 4-bit signals carry no markers
    assert_eq!(
        encode::marker_raw(signal(message(&d, "ValveCommand"), "Valve"), Marker::Error),
        None
    );
    assert_eq!(
        encode::marker_raw(signal(m, "Counter"), Marker::Error),
        None
    );
    for (marker, status) in [
        (Marker::Error, SampleStatus::Error),
        (Marker::NotAvailable, SampleStatus::NotAvailable),
    ] {
        let mut data = [0u8; 64];
        let raw = encode::marker_raw(p, marker).expect("16-bit unsigned");
        assert!(encode::encode_raw(&mut data, m.len, p, raw));
        let mut got = None;
        d.decode(&frame(m, &data), &mut |s| {
            if d.signal_name(&s) == "P_Piston" {
                got = Some(s.status);
            }
        });
        assert_eq!(got, Some(status));
    }
}

#[test]
fn cycle_times_come_from_the_dbc_attributes() {
    // stand.dbc: BA_ "GenMsgCycleTime" 1 ms for 257/258, 10 ms for 288/304, 1000 ms for the
    // oil cooler (29-bit 2566843904) and the status message 320.
    let d = decoder();
    let cycles: Vec<(&str, Option<u32>)> = d
        .messages()
        .iter()
        .map(|m| (m.name.as_str(), m.cycle_ms))
        .collect();
    assert_eq!(
        cycles,
        [
            ("PressuresBoom", Some(1)),
            ("PressuresSupply", Some(1)),
            ("BoomAngle", Some(10)),
            ("ValveCommand", Some(10)),
            ("ET1_OilCooler", Some(1000)),
            ("StandStatus", Some(1000)),
        ]
    );
}

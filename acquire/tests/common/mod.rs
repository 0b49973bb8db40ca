//! Fixtures shared by the integration tests, built in code.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// A candump log with every line kind: classic (11- and 29-bit), empty payload, remote
/// (with and without length, raw DLC), classic with raw DLC, FD (flags 0..7), error
/// frames (controller, bus-off), 6 and 9 decimals, two interfaces (right-aligned as
/// candump does), DROPCOUNT lines, and unknown ids.
pub fn every_kind_log() -> String {
    let mut s = String::new();
    for k in 0..40u64 {
        let t = 1_700_000_000_000_000u64 + k * 1_000; // µs
        let (sec, us) = (t / 1_000_000, t % 1_000_000);
        // P_Piston raw = 10000 + k, LE
        let raw = 10_000 + k as u16;
        s += &format!(
            "({sec:010}.{us:06})  can0 101#{:02X}{:02X}F401070F0000\n",
            raw & 0xFF,
            raw >> 8
        );
        s += &format!("({sec:010}.{us:06}) vcan1 102#4E207B0C0A000000\n");
        if k % 10 == 0 {
            s += &format!("({sec:010}.{us:06})  can0 18FEEE00#0000602800000000\n");
            s += &format!("({sec:010}.{us:06})  can0 123#R\n");
            s += &format!("({sec:010}.{us:06})  can0 124#R8_C\n");
            s += &format!("({sec:010}.{us:06})  can0 125#R3\n");
            s += &format!("({sec:010}.{us:06})  can0 126#\n");
            s += &format!("({sec:010}.{us:06})  can0 7FF#1122334455667788_F\n");
            s += &format!("({sec:010}.{us:06}) vcan1 333##0\n");
            s += &format!("({sec:010}.{us:06}) vcan1 334##1C0FFEE\n");
            s += &format!("({sec:010}.{us:06})  can0 20000004#0000080000000000\n");
            s += &format!("({sec:010}.{us:06})  can0 20000040#0000000000000000\n");
            s += &format!(
                "({sec:010}.{us:06}123) vcan1 1ABCDE00##7{}\n",
                "AB".repeat(64)
            );
            s += "DROPCOUNT: dropped 3 CAN frames on 'can0' socket (total drops 3)\n";
        }
    }
    s
}

/// Path of the binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hydrobench-acquire"))
}

/// The Python of the venv with the official `mcap` reader.
pub fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("HYDROBENCH_PYTHON") {
        return PathBuf::from(p);
    }
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python");
    assert!(
        p.exists(),
        "no Python with the mcap reader: {} does not exist and HYDROBENCH_PYTHON is unset; run `bash tests/run` to create the venv",
        p.display()
    );
    p
}

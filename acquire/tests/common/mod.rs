//! Fixtures shared by the integration tests, built in code.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::io::{Cursor, Seek, Write};
use std::path::PathBuf;
use std::process::Command;

use hydrobench_acquire::decode::Decoder;
use hydrobench_acquire::sink::{McapSink, SinkOptions};
use hydrobench_acquire::stand::StandConfig;

/// The MCAP sink the tests write recordings with: the repository's stand files, no run
/// metadata, the default options, into memory; each `with_` changes one of them.
///
/// ```ignore
/// let mut sink = SinkFixture::new().with_flush_ns(20_000_000).with_interface("can0").build()?;
/// ```
#[derive(Debug, Clone, Default)]
pub struct SinkFixture {
    options: SinkOptions,
    interfaces: Vec<String>,
}

impl SinkFixture {
    /// The defaults.
    pub fn new() -> Self {
        SinkFixture::default()
    }

    /// Chunks closed every `ns` of frame time.
    pub fn with_flush_ns(mut self, ns: u64) -> Self {
        self.options.flush_ns = ns;
        self
    }

    /// Interface `name` registered when the sink is built (indexes in call order).
    pub fn with_interface(mut self, name: &str) -> Self {
        self.interfaces.push(name.to_owned());
        self
    }

    /// The sink writing into a `Cursor<Vec<u8>>` (`finish()?.into_inner()` is the file).
    pub fn build(self) -> Result<McapSink<Cursor<Vec<u8>>>, hydrobench_acquire::Error> {
        self.build_on(Cursor::new(Vec::new()))
    }

    /// The sink writing into `w`.
    pub fn build_on<W: Write + Seek + Send + 'static>(
        self,
        w: W,
    ) -> Result<McapSink<W>, hydrobench_acquire::Error> {
        let stand = StandConfig::from_toml_str(hydrobench_acquire::STAND_TOML)?;
        let decoder = Decoder::new(hydrobench_acquire::STAND_DBC, &stand)?;
        let mut sink = McapSink::new(
            w,
            decoder,
            hydrobench_acquire::STAND_DBC,
            hydrobench_acquire::STAND_TOML,
            &BTreeMap::new(),
            self.options,
        )?;
        for name in &self.interfaces {
            sink.add_interface(name)?;
        }
        Ok(sink)
    }
}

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

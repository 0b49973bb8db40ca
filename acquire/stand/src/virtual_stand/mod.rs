//! [`VirtualStand`]: the CAN traffic a real stand would send, generated from a model trace.
//!
//! Every message of the stand's DBC is sent at its `GenMsgCycleTime` (stand.dbc: 1 ms for
//! the pressures, 10 ms for angle and valve, 1000 ms for oil temperature and status), each
//! message with its own transmit phase (message `i` of the DBC `i * 100 us` after the tick,
//! about the time one 8-byte frame takes on the stand's 1 Mbit/s bus, so frames of one tick
//! follow each other as on a real bus). At each frame time the role signals are the
//! trace's columns interpolated linearly, plus Gaussian sensor noise (per role, in the
//! column unit), then quantised to the DBC factor by [`hydrobench_can::encode`]. The other signals
//! of stand.dbc get what the real modules send: rolling counters, `SensorStatus` with the
//! four transducer OK bits set, `PhiRate` from the trace's `omega_rad_s` (or the slope of
//! `phi_rad`), `ValveMode` 1 (manual), the multiplexed `StandStatus` alternating page 0 (no
//! faults, electronics 35 degC) and page 1 (24 V supply, uptime in s); a signal it does
//! not know is sent as physical 0 (clamped). A role whose column the trace lacks is sent
//! as J1939 not-available.
//!
//! Faults can be injected ([`InjectedFault`]): for a stretch of time a role's signal sends
//! the J1939 error or not-available raw instead of its value, the transducer's OK bit in
//! `SensorStatus` is cleared and the matching `Fault_*` flag of `StandStatus` page 0 set,
//! as a stand with a broken sensor cable does.
//!
//! A transducer's zero error can be added ([`VirtualStandOptions::sensor_offset`]: what
//! its transmitter sends is the trace's value plus the offset plus the noise), and the run
//! can start with a depressurised window ([`VirtualStandOptions::pre_run_ms`]: pump off,
//! valve closed, pressures at 0 gauge) where a recorder's tare measures those zeros. A
//! role with a `[calibration.<role>]` in stand.toml is sent through the inverse of its
//! conversion ([`hydrobench_can::encode::raw_for`]), as a transmitter with that certificate would.
//!
//! Noise comes from a seeded SplitMix64 generator and the Box-Muller transform, so a seed
//! gives the same frames on every machine. With `realtime` the source sleeps until each
//! frame's time (measured from the first call), as a bench does; else it runs as fast
//! as the consumer takes frames.
//!
//! [`record_run`] runs a trace through this source and the same [`hydrobench_store::pipeline::pump`]
//! and [`hydrobench_store::sink::FileSink`] as `import` and `record` into an MCAP file
//! (`virtual_stand/record.rs`, with [`run_metadata`]); the faults are in
//! `virtual_stand/fault.rs`.
//!
//! ```
//! use hydrobench_stand::virtual_stand;
//! use hydrobench_store::reader::Recording;
//! use hydrobench_model::{params::Params, scenario::{run, Scenario, SolverChoice}};
//!
//! let mut scenario = Scenario::bench_series()?;
//! scenario.cycles = 1;
//! scenario.loads_kg.truncate(1);
//! let sim = run(&Params::lv184a10()?, &scenario, true, SolverChoice::default())?;
//! let options = virtual_stand::VirtualStandOptions::default();
//! let mut meta = virtual_stand::run_metadata(&scenario, true, &options);
//! meta.insert("operator".into(), "demo".into());
//! let out = std::env::temp_dir().join(format!("vs-doc-{}.mcap", std::process::id()));
//! let counters = virtual_stand::record_run(&sim.trace, &options, meta, &out, None)?;
//! let rec = Recording::open(&out)?;
//! assert_eq!(rec.frames.len() as u64, counters.frames());
//! assert_eq!(rec.metadata["run"]["accumulator"], "on");
//! std::fs::remove_file(&out)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod canopen;
mod dbc;
mod fault;
mod record;

pub use self::canopen::{
    BOOT_LEAD_NS, CanopenNode, CanopenOptions, CanopenStand, NodeOutage, RESPONSE_NS, SAMPLE_NS,
    dbc_roles, transmitters_of,
};
pub use self::dbc::{DEFAULT_START_NS, PHASE_STEP_NS, VirtualStand, VirtualStandOptions};
pub use self::fault::InjectedFault;
pub use self::record::{RecordOptions, record_run, record_run_with, run_metadata};

//! hydrobench-stand: the virtual stands and the stand twin, a bench without hardware.
//!
//! Beside the data path (bus -> frames -> MCAP -> tables), this crate is the bus: it
//! generates the frames a real stand would send, so that every command from the recorder
//! to the report runs without a bench (`hydrobench demo`, `hydrobench-sim`, the tests, the
//! VM harness). It is the only acquisition crate that needs the model's physics
//! (`hydrobench-model`); the recorder does not link it.
//!
//! - [`twin`]: the stand twin, the plant the virtual stand runs: the paper's plant plus
//!   seal friction, spool dynamics, entrained air, oil temperature, transducers and pump
//!   ripple, and the stand's conditions (worn seals, gas leak, ...).
//! - [`virtual_stand`]: a model or twin trace as the CAN traffic of the stand's DBC
//!   ([`virtual_stand::VirtualStand`], a `Source`), with faults, sensor offsets and a
//!   depressurised pre-run; [`virtual_stand::record_run`] records it through the store's
//!   one pump; [`virtual_stand::CanopenStand`] is the virtual stand as a CANopen bus.
//! - [`device`]: an emulated CiA 404 transmitter (boot-up, NMT states, heartbeat, SDO
//!   server, TPDOs from its own dictionary, EMCY, power cuts), sans I/O.
//!
//! The binary `hydrobench-sim` (`hydrobench-acquire sim` runs it) puts these on a file, a
//! candump log or a SocketCAN bus.
//!
//! ```
//! use hydrobench_stand::virtual_stand::{VirtualStand, VirtualStandOptions};
//! use hydrobench_can::{decode::Decoder, source::Source, stand::StandConfig};
//! use hydrobench_model::{params::Params, scenario::{run, Scenario, SolverChoice}};
//!
//! let mut scenario = Scenario::bench_series()?;
//! scenario.cycles = 1;
//! scenario.loads_kg.truncate(1);
//! let sim = run(&Params::lv184a10()?, &scenario, true, SolverChoice::default())?;
//! let stand = StandConfig::from_toml_str(hydrobench_can::STAND_TOML)?;
//! let decoder = Decoder::new(hydrobench_can::STAND_DBC, &stand)?;
//! let options = VirtualStandOptions::default();
//! let mut source = VirtualStand::new(&sim.trace, &decoder, &options)?;
//! let mut frames = 0u64;
//! while source.next_event()?.is_some() {
//!     frames += 1;
//! }
//! assert!(frames > 1000);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod device;
pub mod twin;
pub mod virtual_stand;

pub use hydrobench_can::{Error, Result};

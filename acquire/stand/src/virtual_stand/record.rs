//! A model run recorded through the virtual stand: [`record_run`] and the run metadata
//! it is written with ([`run_metadata`]).

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::AtomicBool;

use hydrobench_model::bench::{Accumulator, key};
use hydrobench_model::scenario::Scenario;
use hydrobench_model::trace::Trace;

use super::dbc::{VirtualStand, VirtualStandOptions};
use crate::{Error, Result};
use hydrobench_can::calibration;
use hydrobench_can::decode::Decoder;
use hydrobench_can::stand::StandConfig;
use hydrobench_store::pipeline::{self, Report};
use hydrobench_store::sink::{Counters, FileSink, Rotation, SinkOptions};
use hydrobench_store::tare::{Meter, TareSpec};

/// The `run` metadata of a virtual-stand run of `scenario`: `source = virtual-stand`,
/// `accumulator = on|off`, `seed`, `scenario`, `cycles`, `load_kg` (the mean load of the
/// cycles), `loads_kg` (comma-separated, one per cycle), `t_oil_c`, `start_ns` and the
/// noise per role (`noise.<role>` in the column unit); with injected faults `faults`
/// (`role:from..to:error|na`, comma-separated), with zero errors `sensor_offset.<role>`, with
/// a depressurised window `pre_run_ms`.
pub fn run_metadata(
    scenario: &Scenario,
    accumulator: bool,
    options: &VirtualStandOptions,
) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert(key::SOURCE.into(), "virtual-stand".into());
    m.insert(
        key::ACCUMULATOR.into(),
        Accumulator::from_connected(accumulator).as_str().into(),
    );
    m.insert(key::SEED.into(), options.seed.to_string());
    m.insert(key::SCENARIO.into(), scenario.name.clone());
    m.insert(key::CYCLES.into(), scenario.cycles.to_string());
    if !scenario.loads_kg.is_empty() {
        let mean = scenario.loads_kg.iter().sum::<f64>() / scenario.loads_kg.len() as f64;
        m.insert(key::LOAD_KG.into(), mean.to_string());
        let list: Vec<String> = scenario.loads_kg.iter().map(|l| l.to_string()).collect();
        m.insert(key::LOADS_KG.into(), list.join(","));
    }
    m.insert(key::T_OIL_C.into(), scenario.t_oil_c.to_string());
    m.insert(key::TRACE_ORIGIN_NS.into(), options.start_ns.to_string());
    for (r, sigma) in &options.noise {
        m.insert(
            format!("{}{}", key::NOISE_PREFIX, r.key()),
            sigma.to_string(),
        );
    }
    if !options.faults.is_empty() {
        let list: Vec<String> = options.faults.iter().map(ToString::to_string).collect();
        m.insert(key::FAULTS.into(), list.join(","));
    }
    for (r, offset) in &options.sensor_offset {
        m.insert(
            format!("{}{}", key::SENSOR_OFFSET_PREFIX, r.key()),
            offset.to_string(),
        );
    }
    if options.pre_run_ms > 0 {
        m.insert(key::PRE_RUN_MS.into(), options.pre_run_ms.to_string());
    }
    m
}

/// Records `trace` through the virtual stand into the MCAP file `out`, through the same
/// [`hydrobench_store::pipeline::pump`] and [`FileSink`] as `hydrobench-acquire import` and `record`.
///
/// `metadata` goes into the `run` record (e.g. from [`run_metadata`] plus `operator`);
/// `source = virtual-stand`, `seed`, `stand` and `tool` are added when it lacks them.
/// `progress(frames_sent, total_frames)` is called about every 200 ms. Returns the
/// sink's counters. An existing `out` is refused ([`Error::Exists`]); see
/// [`record_run_with`] to overwrite it.
pub fn record_run(
    trace: &Trace,
    options: &VirtualStandOptions,
    metadata: BTreeMap<String, String>,
    out: &Path,
    progress: Option<&mut dyn FnMut(u64, u64)>,
) -> Result<Counters> {
    let how = RecordOptions::default();
    record_run_with(trace, options, metadata, out, &how, progress)
}

/// How [`record_run_with`] records, beyond what [`record_run`] does.
#[derive(Debug, Clone, Default)]
pub struct RecordOptions {
    /// The recorder measures this tare at the start, as `record --tare` does
    /// ([`FileSink::set_tare`]: a refused tare removes the file and is an
    /// [`Error::Tare`]).
    pub tare: Option<TareSpec>,
    /// Overwrite `out` if it exists (`--force`; `hydrobench demo` rewrites its own runs).
    pub overwrite: bool,
}

/// [`record_run`] as `how` says.
pub fn record_run_with(
    trace: &Trace,
    options: &VirtualStandOptions,
    metadata: BTreeMap<String, String>,
    out: &Path,
    how: &RecordOptions,
    progress: Option<&mut dyn FnMut(u64, u64)>,
) -> Result<Counters> {
    let stand = StandConfig::from_toml_str(&options.stand_toml)?;
    let decoder = Decoder::new(&options.dbc, &stand)?;
    let meter = how
        .tare
        .as_ref()
        .map(|t| Meter::new(t.clone(), &stand))
        .transpose()?;
    let mut source = VirtualStand::new(trace, &decoder, options)?;
    let total = source.total_frames();
    let mut meta = metadata;
    meta.entry(key::SOURCE.into())
        .or_insert_with(|| "virtual-stand".into());
    meta.entry(key::SEED.into())
        .or_insert_with(|| options.seed.to_string());
    meta.entry(key::STAND.into())
        .or_insert_with(|| stand.name.clone());
    meta.entry(key::TOOL.into())
        .or_insert_with(|| concat!("hydrobench-acquire ", env!("CARGO_PKG_VERSION")).to_owned());
    for (k, v) in calibration::metadata(&stand.calibration) {
        meta.entry(k).or_insert(v);
    }
    let mut sink = FileSink::create(
        out,
        decoder,
        &options.dbc,
        &options.stand_toml,
        &meta,
        SinkOptions {
            overwrite: how.overwrite,
            ..SinkOptions::default()
        },
        Rotation::default(),
    )
    .map_err(|e| with_path(e, out))?;
    if let Some(m) = meter {
        sink.set_tare(m);
    }
    let stop = AtomicBool::new(false);
    let mut progress = progress;
    let result = pipeline::pump(&mut source, &mut sink, &stop, &mut |r| {
        if let (Report::Progress { position, .. }, Some(f)) = (r, progress.as_mut()) {
            f(position, total);
        }
    });
    let finished = sink.finish();
    result?;
    let (_files, counters) = finished.map_err(|e| with_path(e, out))?;
    if let Some(f) = progress.as_mut() {
        f(total, total);
    }
    Ok(counters)
}

/// Names the file in a bare I/O error of writing it.
fn with_path(e: Error, path: &Path) -> Error {
    match e {
        Error::Io(io) => Error::file(format!("writing {}", path.display()), io),
        other => other,
    }
}

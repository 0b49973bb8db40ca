//! The one-hour recording of the harness's Analyse workload (`support/hour_trace.rs`: 400
//! cycles, pressures at 1 kHz, angle and valve at 100 Hz, as data/stand.dbc sends them)
//! analysed end to end: MCAP read, raw frames decoded, channels aligned, cycles and
//! per-cycle figures. Setup (recording the file through the virtual
//! stand) is not timed.
//!
//! `cargo bench -p hydrobench-analyse --bench analyse`

use std::collections::BTreeMap;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use hydrobench_analyse::analysis::{Options, analyse_runs};
use hydrobench_model::bench::{Accumulator, key};
use hydrobench_stand::virtual_stand::{VirtualStandOptions, record_run};

#[path = "support/hour_trace.rs"]
mod hour_trace;

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path: PathBuf = dir.path().join("hour.mcap");
    let mut meta = BTreeMap::new();
    meta.insert(key::ACCUMULATOR.to_owned(), Accumulator::On.to_string());
    record_run(
        &hour_trace::trace(3600.0),
        &VirtualStandOptions::default(),
        meta,
        &path,
        None,
    )
    .expect("recording the hour");
    let opts = Options::new(vec![key::ACCUMULATOR.into()]).expect("built-in parameters");
    let mut group = c.benchmark_group("analyse");
    group.sample_size(10);
    group.bench_function("one_hour_1khz_recording", |b| {
        b.iter(|| {
            let a = analyse_runs(std::slice::from_ref(&path), &opts).expect("analysis");
            assert_eq!(a.runs[0].cycles.len(), 400);
            a
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! A one-hour recording at 1 kHz (all four pressure channels; angle and valve at 100 Hz, as
//! data/stand.dbc sends them) analysed end to end: MCAP read, raw frames decoded, channels
//! aligned, cycles and per-cycle figures. Setup (recording the file through the virtual
//! stand) is not timed.
//!
//! `cargo bench -p hydrobench-analyse --bench analyse`

use std::collections::BTreeMap;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use hydrobench_acquire::virtual_stand::{VirtualStandOptions, record_run};
use hydrobench_analyse::analysis::{Options, analyse_runs};
use hydrobench_model::trace::{
    P_ACCUMULATOR_MPA, P_PISTON_MPA, P_PUMP_MPA, P_ROD_MPA, PHI_RAD, T_OIL_C, Trace, VALVE_PCT,
};

/// One hour of 9 s bench cycles (lower 2 s, hold 1 s, lift 3 s, hold 3 s), 5 ms rows.
fn hour_trace() -> Trace {
    let dt = 0.005;
    let rows = (3600.0 / dt) as usize;
    let t: Vec<f64> = (0..rows).map(|i| i as f64 * dt).collect();
    let mut cols: [Vec<f64>; 7] = Default::default();
    for &ti in &t {
        let c = ti % 9.0;
        let (phi, p, v, pa) = if c < 2.0 {
            (0.5 - 0.25 * c, 3.0, -100.0, 10.0 + c)
        } else if c < 3.0 {
            (0.0, 8.0, 0.0, 12.0)
        } else if c < 6.0 {
            let s = c - 3.0;
            let spike = if s < 0.2 {
                4.0 * (s / 0.2 * std::f64::consts::PI).sin()
            } else {
                0.0
            };
            (s / 6.0, 14.0 + spike, 100.0, 12.0 - 2.0 * s / 3.0)
        } else {
            let s = c - 6.0;
            (
                0.5,
                8.0 + 1.5 * (-s / 0.4).exp() * (s * 25.0).cos(),
                0.0,
                10.0,
            )
        };
        for (k, x) in [phi, p, 0.3, pa, p + 0.5, v, 40.0].into_iter().enumerate() {
            cols[k].push(x);
        }
    }
    let mut trace = Trace::new(t);
    let names = [
        PHI_RAD,
        P_PISTON_MPA,
        P_ROD_MPA,
        P_ACCUMULATOR_MPA,
        P_PUMP_MPA,
        VALVE_PCT,
        T_OIL_C,
    ];
    for (name, col) in names.into_iter().zip(cols) {
        trace.set_column(name, col);
    }
    trace
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path: PathBuf = dir.path().join("hour.mcap");
    let mut meta = BTreeMap::new();
    meta.insert("accumulator".to_owned(), "on".to_owned());
    record_run(
        &hour_trace(),
        &VirtualStandOptions::default(),
        meta,
        &path,
        None,
    )
    .expect("recording the hour");
    let opts = Options::new(vec!["accumulator".into()]).expect("built-in parameters");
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

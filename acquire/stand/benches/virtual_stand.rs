//! Throughput of the virtual stand: frame generation alone, and generation + decode + MCAP
//! (what `hydrobench-acquire sim --out` and `hydrobench demo` do), on one bench cycle
//! (11.4 s of trace, 25203 frames).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hydrobench_acquire::decode::Decoder;
use hydrobench_acquire::source::Source;
use hydrobench_acquire::stand::StandConfig;
use hydrobench_stand::virtual_stand::{RecordOptions, record_run_with, run_metadata};
use hydrobench_stand::virtual_stand::{VirtualStand, VirtualStandOptions};

#[path = "support/one_cycle.rs"]
mod one_cycle;
use one_cycle::one_cycle;

fn bench(c: &mut Criterion) {
    let (scenario, trace) = one_cycle();
    let options = VirtualStandOptions::default();
    let stand = StandConfig::from_toml_str(hydrobench_acquire::STAND_TOML).expect("stand");
    let decoder = Decoder::new(hydrobench_acquire::STAND_DBC, &stand).expect("dbc");
    let frames = VirtualStand::new(&trace, &decoder, &options)
        .expect("stand")
        .total_frames();
    let mut g = c.benchmark_group("virtual_stand_one_cycle");
    g.throughput(Throughput::Elements(frames));
    g.sample_size(10);
    g.bench_function("frames", |b| {
        b.iter(|| {
            let mut src = VirtualStand::new(&trace, &decoder, &options).expect("stand");
            let mut n = 0u64;
            while let Some(_e) = src.next_event().expect("event") {
                n += 1;
            }
            n
        })
    });
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("bench.mcap");
    // every iteration writes the same file again
    let how = RecordOptions {
        tare: None,
        overwrite: true,
    };
    g.bench_function("frames_to_mcap", |b| {
        b.iter(|| {
            record_run_with(
                &trace,
                &options,
                run_metadata(&scenario, true, &options),
                &out,
                &how,
                None,
            )
            .expect("records")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! Throughput of `hydrobench-acquire import` on the stand's traffic (one bench cycle of the
//! virtual stand written as a candump -l log, 25,203 frames), by stage: parsing the log,
//! parsing + DBC decoding, and the whole import (parse, decode, JSON, zstd chunks, MCAP
//! into memory, through the pipeline as `import` runs it). `cargo bench -p
//! hydrobench-acquire --bench import`.

use std::collections::BTreeMap;
use std::io::{BufReader, Cursor};
use std::sync::atomic::AtomicBool;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hydrobench_acquire::candump::{export_format, write_frame};
use hydrobench_acquire::decode::Decoder;
use hydrobench_acquire::pipeline;
use hydrobench_acquire::sink::{McapSink, SinkOptions};
use hydrobench_acquire::source::{CandumpSource, Source, SourceEvent};
use hydrobench_acquire::stand::StandConfig;
use hydrobench_stand::virtual_stand::{VirtualStand, VirtualStandOptions};

#[path = "support/one_cycle.rs"]
mod one_cycle;
use one_cycle::one_cycle;

fn bench(c: &mut Criterion) {
    let (_, trace) = one_cycle();
    let options = VirtualStandOptions {
        start_ns: 1_700_000_000_000_000_000,
        ..VirtualStandOptions::default()
    };
    let stand = StandConfig::from_toml_str(hydrobench_acquire::STAND_TOML).expect("stand");
    let decoder = Decoder::new(hydrobench_acquire::STAND_DBC, &stand).expect("dbc");
    let mut src = VirtualStand::new(&trace, &decoder, &options).expect("stand");
    let mut log = Vec::new();
    let mut frames = 0u64;
    while let Some(e) = src.next_event().expect("event") {
        if let SourceEvent::Frame(f) = e {
            write_frame(&mut log, "can0", &f, export_format(f.t_ns, "can0", 0));
            frames += 1;
        }
    }
    let source = || CandumpSource::new(BufReader::with_capacity(1 << 16, &log[..]), false);

    let mut g = c.benchmark_group("import_one_cycle");
    g.throughput(Throughput::Elements(frames));
    g.sample_size(20);
    g.bench_function("parse", |b| {
        b.iter(|| {
            let mut s = source();
            let mut n = 0u64;
            while let Some(e) = s.next_event().expect("event") {
                n += u64::from(matches!(e, SourceEvent::Frame(_)));
            }
            n
        })
    });
    g.bench_function("parse_decode", |b| {
        b.iter(|| {
            let mut s = source();
            let mut n = 0u64;
            while let Some(e) = s.next_event().expect("event") {
                if let SourceEvent::Frame(f) = e {
                    decoder.decode(&f, &mut |x| n += u64::from(x.raw > 0));
                }
            }
            n
        })
    });
    g.bench_function("import_to_mcap", |b| {
        b.iter(|| {
            let mut s = source();
            let mut sink = McapSink::new(
                Cursor::new(Vec::with_capacity(4 << 20)),
                decoder.clone(),
                hydrobench_acquire::STAND_DBC,
                hydrobench_acquire::STAND_TOML,
                &BTreeMap::new(),
                SinkOptions::default(),
            )
            .expect("sink");
            pipeline::pump(&mut s, &mut sink, &AtomicBool::new(false), &mut |_| {})
                .expect("import");
            sink.finish().expect("finish").into_inner().len()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

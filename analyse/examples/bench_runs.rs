//! The input of the benchmark's Catalog workload (bench/workloads/catalog_runs.py): N
//! recordings of the bench series (11 cycles each, as `hydrobench demo` records them),
//! alternately without and with the accumulator, on three stands, six a day from
//! 2026-01-01, each with its own noise seed (so each file has its own content and hash).
//! Deterministic: the same arguments give the same files; files already there are kept.
//!
//! `cargo run --release -p hydrobench-analyse --example bench_runs -- DIR N`

use std::path::PathBuf;
use std::process::ExitCode;

use hydrobench_model::bench::key;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{self, Scenario, SolverChoice};
use hydrobench_stand::virtual_stand::{VirtualStandOptions, record_run, run_metadata};
use rayon::prelude::*;

/// 2026-01-01 12:00 UTC [s] (`date -u -d "2026-01-01 12:00" +%s`).
const FIRST_NOON_S: u64 = 1_767_268_800;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (dir, n) = match args.as_slice() {
        [dir, n] => match n.parse::<usize>() {
            Ok(n) => (PathBuf::from(dir), n),
            Err(e) => {
                eprintln!("N {n:?}: {e}");
                return ExitCode::from(2);
            }
        },
        _ => {
            eprintln!("usage: bench_runs DIR N");
            return ExitCode::from(2);
        }
    };
    match generate(&dir, n) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bench_runs {}: {e}", dir.display());
            ExitCode::FAILURE
        }
    }
}

fn generate(
    dir: &std::path::Path,
    n: usize,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    std::fs::create_dir_all(dir)?;
    let params = Params::lv184a10()?;
    let bench = Scenario::bench_series()?;
    let traces = [false, true]
        .map(|acc| scenario::run(&params, &bench, acc, SolverChoice::default()).map(|r| r.trace));
    let [off, on] = traces;
    let (off, on) = (off?, on?);
    (0..n).into_par_iter().try_for_each(|i| {
        let path = dir.join(format!("run-{i:05}.mcap"));
        if path.exists() {
            return Ok(());
        }
        let accumulator = i % 2 == 1;
        let options = VirtualStandOptions {
            seed: i as u64 + 1,
            ..VirtualStandOptions::default()
        };
        let mut meta = run_metadata(&bench, accumulator, &options);
        meta.insert(key::STAND.into(), format!("stand-{}", i % 3 + 1));
        let started_s = FIRST_NOON_S + (i / 6) as u64 * 86_400 + (i % 6) as u64 * 600;
        meta.insert(
            key::RECORDING_STARTED_UNIX_NS.into(),
            (started_s * 1_000_000_000).to_string(),
        );
        let tmp = path.with_extension("part");
        record_run(
            if accumulator { &on } else { &off },
            &options,
            meta,
            &tmp,
            None,
        )?;
        std::fs::rename(&tmp, &path)?;
        Ok(())
    })
}

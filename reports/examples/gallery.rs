//! Writes every figure in English and Russian plus a sample report for each language into
//! a folder, from the test fixtures (synthetic data, the Table 1 reference peaks):
//!
//! `cargo run -p hydrobench-reports --example gallery -- OUT_DIR`

#[path = "../tests/common/mod.rs"]
mod common;

use hydrobench_reports::{Lang, summary_json, write_file, write_report, write_summary};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::path::PathBuf::from(std::env::args().nth(1).ok_or("usage: gallery OUT_DIR")?);
    std::fs::create_dir_all(&out)?;
    let input = out.join("fixture-input.bin");
    write_file(&input, b"abc")?;
    let started = std::time::Instant::now();
    for lang in [Lang::En, Lang::Ru] {
        let report = common::sample_report(lang, &input);
        let dir = out.join(format!("report-{lang}"));
        for (i, f) in report.figures.iter().enumerate() {
            std::fs::create_dir_all(&dir)?;
            write_file(&dir.join(format!("figure-{}.png", i + 1)), &f.png)?;
        }
        let index = write_report(&dir, &report)?;
        write_summary(&dir, &summary_json(&report)?)?;
        println!("{}", index.display());
    }
    eprintln!(
        "16 figures and 2 reports in {:.2} s",
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

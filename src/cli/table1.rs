//! `hydrobench table1`: Excel's Descriptive Statistics (the paper's Table 1) for columns of a
//! CSV or Parquet file.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use hydrobench_analyse::stats::descriptive;
use hydrobench_analyse::table::read_numeric_columns;
use hydrobench_reports::Lang;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Table file (.csv with a header line, or .parquet).
    pub file: PathBuf,
    /// Column to describe (repeatable); every numeric column when omitted.
    #[arg(long = "column")]
    pub columns: Vec<String>,
    /// Print JSON keyed by column name instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Language of the printed row names: en, or ru (the paper's names, decimal comma).
    #[arg(long, default_value = "en", ignore_case = true, value_parser = super::lang_parser())]
    pub lang: Lang,
}

/// Runs the command.
pub fn run(args: Args, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    let columns = read_numeric_columns(&args.file, &args.columns)
        .with_context(|| format!("reading {}", args.file.display()))?;
    let mut described = Vec::new();
    for col in columns {
        if col.missing > 0 {
            eprintln!(
                "warning: column {}: {} blank cells left out",
                col.name, col.missing
            );
        }
        let d = descriptive(&col.values)
            .with_context(|| format!("column {} of {}", col.name, args.file.display()))?;
        described.push((col.name, d));
    }
    if args.json {
        let map: serde_json::Map<String, serde_json::Value> = described
            .iter()
            .map(|(n, d)| Ok((n.clone(), serde_json::to_value(d)?)))
            .collect::<serde_json::Result<_>>()?;
        writeln!(out, "{}", serde_json::to_string_pretty(&map)?)?;
    } else {
        super::print::table1(out, &described, args.lang, Default::default())?;
    }
    Ok(ExitCode::SUCCESS)
}

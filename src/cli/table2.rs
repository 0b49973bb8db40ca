//! `hydrobench table2`: Excel's Regression output with Pearson and Spearman correlation (the
//! paper's Table 2) for two columns of a CSV or Parquet file.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use hydrobench_analyse::stats::regression;
use hydrobench_analyse::table::read_numeric_columns;
use hydrobench_reports::Lang;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Table file (.csv with a header line, or .parquet).
    pub file: PathBuf,
    /// Column of the explanatory variable x.
    #[arg(long)]
    pub x: String,
    /// Column of the response y.
    #[arg(long)]
    pub y: String,
    /// Print JSON (`x`, `y` and the statistics) instead of the tables.
    #[arg(long)]
    pub json: bool,
    /// Language of the printed row names: en, or ru (the paper's names, decimal comma).
    #[arg(long, default_value = "en", ignore_case = true, value_parser = super::lang_parser())]
    pub lang: Lang,
}

/// Runs the command.
pub fn run(args: Args, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    let cols = read_numeric_columns(&args.file, &[args.x.clone(), args.y.clone()])
        .with_context(|| format!("reading {}", args.file.display()))?;
    let [x, y] = cols.as_slice() else {
        bail!("expected two columns, got {}", cols.len());
    };
    if x.missing > 0 || y.missing > 0 {
        // Pairs cannot be formed once blank cells are dropped from one column only.
        bail!(
            "{}: blank cells in {} ({}) or {} ({}): regression needs complete pairs",
            args.file.display(),
            x.name,
            x.missing,
            y.name,
            y.missing
        );
    }
    let r = regression(&x.values, &y.values)
        .with_context(|| format!("{} against {} in {}", y.name, x.name, args.file.display()))?;
    if args.json {
        let mut v = serde_json::to_value(&r)?;
        if let serde_json::Value::Object(map) = &mut v {
            map.insert("x".to_owned(), x.name.clone().into());
            map.insert("y".to_owned(), y.name.clone().into());
        }
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        super::print::table2(out, &x.name, &y.name, &r, args.lang)?;
    }
    Ok(ExitCode::SUCCESS)
}

//! `hydrobench report LAKE/ --since DATE [--stand NAME]`: the trend figures of a catalog
//! (`hydrobench_analyse::report::trends`), and the per-day table printed.

use std::io::Write;
use std::process::ExitCode;

use hydrobench_analyse::catalog::is_date;
use hydrobench_analyse::report::trends::{TrendOptions, build};

/// Writes the trend figures and prints the per-day table; exit 0.
pub fn run(o: &TrendOptions<'_>, out: &mut impl Write) -> anyhow::Result<ExitCode> {
    if let Some(d) = o.since {
        anyhow::ensure!(is_date(d), "--since {d:?}: expected a date YYYY-MM-DD");
    }
    let trends = build(o)?;
    super::print::trend_days(out, &trends, o.lang)?;
    Ok(ExitCode::SUCCESS)
}

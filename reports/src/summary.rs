//! `summary.json`: the report's numbers for machines (and for the demo's end-to-end test).
//!
//! Keys: `table1` (`without`, `with`: the [`DescriptiveStats`](crate::DescriptiveStats)
//! field names), `table2` (Excel's Regression output and the correlations: the
//! [`Table2`](crate::Table2) field names, or null), `residuals`
//! (`{phase, samples, rms_mpa, mean_mpa, share}` per phase of the cycle), `peak_ratio`,
//! `accumulator_energy_share` (numbers or null), `cycles` (per-cycle rows
//! `{series, run, cycle, peak_mpa}`), `energy` (`{cycle, lift_j, stored_j, returned_j, delivered_j}`),
//! `flags`, `diagnosis` (per run and quantity `{run, accumulator, quantity, estimate, se,
//! nominal, unit, verdict, rule, evidence, action}`), `inputs` (`{path, bytes, sha256}`), `software`, `lang`.

use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use crate::{Report, Result};

/// The numbers of `report` as JSON (see the module docs for the keys).
pub fn summary_json(report: &Report) -> Result<Value> {
    Ok(json!({
        "lang": report.lang,
        "table1": serde_json::to_value(&report.table1)?,
        "table2": serde_json::to_value(&report.table2)?,
        "residuals": serde_json::to_value(&report.residuals)?,
        "peak_ratio": report.peak_ratio,
        "accumulator_energy_share": report.accumulator_energy_share,
        "cycles": serde_json::to_value(&report.cycles)?,
        "energy": serde_json::to_value(&report.energy)?,
        "flags": serde_json::to_value(&report.flags)?,
        "diagnosis": serde_json::to_value(&report.condition)?,
        "inputs": serde_json::to_value(&report.inputs)?,
        "software": serde_json::to_value(&report.software)?,
    }))
}

/// Writes `summary` pretty-printed to `dir/summary.json` (creating `dir`); returns the path.
///
/// Takes any JSON value, so a caller can extend [`summary_json`]'s output first.
pub fn write_summary(dir: &Path, summary: &Value) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).map_err(|source| crate::Error::Io {
        action: "creating",
        path: dir.display().to_string(),
        source,
    })?;
    let path = dir.join("summary.json");
    let mut text = serde_json::to_string_pretty(summary)?;
    text.push('\n');
    crate::write_file(&path, text.as_bytes())?;
    Ok(path)
}

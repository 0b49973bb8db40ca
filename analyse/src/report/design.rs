//! The report's Design section from a `hydrobench design` folder: its design.json mapped
//! into [`DesignSection`], the Pareto figure drawn again in the report's language.

use std::path::Path;

use hydrobench_reports::Lang;
use hydrobench_reports::design::{
    DesignConstraint, DesignParameter, DesignSection, ParetoFigure, pareto_png,
};
use serde_json::Value;

use crate::{Error, Result};

/// The section of the design in `dir` (its design.json), in `lang`.
///
/// Errors: no design.json, or one that `hydrobench design` did not write (a field missing).
pub fn load(dir: &Path, lang: Lang) -> Result<DesignSection> {
    let path = dir.join("design.json");
    let text = std::fs::read_to_string(&path).map_err(|source| Error::File {
        action: "reading",
        path: path.clone(),
        source,
    })?;
    let bad = |what: &str| {
        Error::Design(format!(
            "{}: not a design.json of hydrobench design ({what})",
            path.display()
        ))
    };
    let v: Value = serde_json::from_str(&text).map_err(|e| bad(&e.to_string()))?;
    let num = |v: &Value, what: &str| v.as_f64().ok_or_else(|| bad(what));
    let pair = |v: &Value| -> Result<(f64, f64)> {
        Ok((
            num(&v["peak_mpa"], "peak_mpa")?,
            num(&v["energy_share"], "energy_share")?,
        ))
    };
    let free = v["free"].as_array().ok_or_else(|| bad("free"))?;
    let mut parameters = Vec::new();
    for f in free {
        let key = f["key"].as_str().ok_or_else(|| bad("free.key"))?.to_owned();
        parameters.push(DesignParameter {
            unit: hydrobench_model::params::parameter_specs()
                .find(|(k, ..)| *k == key)
                .map_or(String::new(), |(_, unit, _)| unit.to_owned()),
            baseline: num(&v["baseline"]["values"][&key], "baseline.values")?,
            chosen: num(&v["chosen"][&key], "chosen")?,
            min: num(&f["min"], "free.min")?,
            max: num(&f["max"], "free.max")?,
            key,
        });
    }
    let p = &v["prediction"];
    let (base, chosen) = (pair(&v["baseline"]["figures"])?, pair(&v["figures"])?);
    let interval = |name: &str| -> Result<(f64, f64)> {
        Ok((
            num(&p[name]["lower_95"], "prediction")?,
            num(&p[name]["upper_95"], "prediction")?,
        ))
    };
    let (plo, phi) = interval("peak_mpa")?;
    let (slo, shi) = interval("energy_share")?;
    let constraints = v["constraints"]
        .as_array()
        .ok_or_else(|| bad("constraints"))?
        .iter()
        .map(|c| {
            Ok(DesignConstraint {
                name: c["name"]
                    .as_str()
                    .ok_or_else(|| bad("constraints.name"))?
                    .to_owned(),
                value: c["value"].as_f64().unwrap_or(f64::NAN),
                satisfied: c["satisfied"].as_bool().unwrap_or(false),
                active: c["active"].as_bool().unwrap_or(false),
                source: c["source"].as_str().unwrap_or_default().to_owned(),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let front: Vec<(f64, f64)> = v["pareto"]
        .as_array()
        .map(|a| a.iter().filter_map(|p| pair(p).ok()).collect())
        .unwrap_or_default();
    let figure = ParetoFigure {
        lang,
        evaluated: Vec::new(),
        front: front.clone(),
        baseline: base,
        chosen,
    };
    Ok(DesignSection {
        objective: v["objective"].as_str().unwrap_or_default().to_owned(),
        feasible: v["feasible"].as_bool().unwrap_or(false),
        parameters,
        peak_mpa: (base.0, chosen.0, plo, phi),
        energy_share: (base.1, chosen.1, slo, shi),
        constraints,
        cycles: v["cycles"].as_array().map_or(0, Vec::len),
        pareto_png: Some(pareto_png(&figure)?),
        front: front.len(),
    })
}

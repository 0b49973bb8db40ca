//! The accepted condition of a stand (`hydrobench diagnose --save-baseline`) and the drift
//! gate against it (`hydrobench check --baseline`).
//!
//! A baseline holds, per series (with / without the accumulator) and quantity, the mean of
//! the diagnosed runs' estimates and its standard error (the larger of the runs' scatter
//! SD/sqrt(n) and their mean standard error/sqrt(n)), the runs' SHA-256, the stand named
//! by their metadata and the SHA-256 of the parameter file's text as the model reads it.
//! A later run fails the gate on a quantity that moved by more than its tolerance
//! ([`Quantity::baseline_tolerance`]) *and* by more than k standard errors of the
//! difference (k = 3 by default): the first keeps statistically significant but
//! irrelevant moves from failing, the second keeps scatter from failing.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

use hydrobench_model::params::Params;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::{Nominal, Quantity, RunDiagnosis};
use crate::{Error, Result};

/// The baseline file's format version.
pub const SCHEMA: u32 = 1;

/// Default k of the gate.
pub const DEFAULT_K: f64 = 3.0;

/// One accepted run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaselineRun {
    /// The recording, as given.
    pub path: String,
    /// SHA-256 of its bytes (hex).
    pub sha256: String,
    /// With the accumulator.
    pub accumulator: bool,
}

/// One accepted quantity of one series.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaselineQuantity {
    /// [`Quantity::key`].
    pub key: String,
    /// With the accumulator.
    pub accumulator: bool,
    /// Mean estimate (SI, [`Quantity::unit`]).
    pub estimate: f64,
    /// Its standard error.
    pub se: f64,
    /// Runs it is the mean of.
    pub runs: usize,
}

/// The accepted condition of a stand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    /// [`SCHEMA`].
    pub schema: u32,
    /// The stand (run metadata `stand`), when the runs name one.
    pub stand: Option<String>,
    /// SHA-256 of the parameter file as the model reads it ([`params_digest`]).
    pub params_sha256: String,
    /// The runs.
    pub runs: Vec<BaselineRun>,
    /// The quantities.
    pub quantities: Vec<BaselineQuantity>,
}

/// SHA-256 (hex) of `params` in their canonical text (the values the model uses, not the
/// file's comments).
pub fn params_digest(params: &Params) -> String {
    hex(&Sha256::digest(params.to_toml_string("").as_bytes()))
}

/// SHA-256 (hex) of the file at `path`.
pub fn file_digest(path: &Path) -> Result<String> {
    let failed = |source| Error::File {
        action: "reading",
        path: path.to_path_buf(),
        source,
    };
    let mut f = std::fs::File::open(path).map_err(failed)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf).map_err(failed)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(hex(&h.finalize()))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

impl Baseline {
    /// The baseline of `diagnoses` (with the files' `sha256`), the stand `stand` and the
    /// model `params`. Only findings with an estimate and a standard error enter.
    pub fn from_diagnoses(
        diagnoses: &[(RunDiagnosis, String)],
        stand: Option<String>,
        params: &Params,
    ) -> Baseline {
        let mut by: BTreeMap<(bool, Quantity), Vec<(f64, f64)>> = BTreeMap::new();
        for (d, _) in diagnoses {
            for f in &d.findings {
                if let (Some(e), Some(se)) = (f.estimate, f.se) {
                    by.entry((d.accumulator, f.quantity))
                        .or_default()
                        .push((e, se));
                }
            }
        }
        let quantities = by
            .into_iter()
            .map(|((accumulator, q), v)| {
                let n = v.len() as f64;
                let mean = v.iter().map(|x| x.0).sum::<f64>() / n;
                let scatter = if v.len() > 1 {
                    (v.iter().map(|x| (x.0 - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
                } else {
                    0.0
                };
                let se_mean = v.iter().map(|x| x.1).sum::<f64>() / n;
                BaselineQuantity {
                    key: q.key().to_owned(),
                    accumulator,
                    estimate: mean,
                    se: scatter.max(se_mean) / n.sqrt(),
                    runs: v.len(),
                }
            })
            .collect();
        Baseline {
            schema: SCHEMA,
            stand,
            params_sha256: params_digest(params),
            runs: diagnoses
                .iter()
                .map(|(d, sha)| BaselineRun {
                    path: d.path.clone(),
                    sha256: sha.clone(),
                    accumulator: d.accumulator,
                })
                .collect(),
            quantities,
        }
    }

    /// As a TOML document.
    pub fn to_toml_string(&self) -> String {
        let body = toml::to_string(self).unwrap_or_default();
        format!(
            "# hydrobench diagnose baseline: the accepted condition of the stand (SI units).\n\
             # hydrobench check --baseline THIS RUNS fails when a quantity moves beyond its\n\
             # tolerance and k standard errors.\n{body}"
        )
    }

    /// Reads a baseline file. Errors name the file: unreadable, not TOML, another schema.
    pub fn load(path: &Path) -> Result<Baseline> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| Error::File {
            action: "reading",
            path: path.to_path_buf(),
            source,
        })?;
        let b: Baseline = toml::from_str(&text)
            .map_err(|e| Error::Diagnose(format!("baseline {name}: not a baseline file: {e}")))?;
        if b.schema != SCHEMA {
            return Err(Error::Diagnose(format!(
                "baseline {name}: schema {}, this hydrobench reads {SCHEMA}",
                b.schema
            )));
        }
        Ok(b)
    }

    /// Refuses a baseline of another stand or another parameter file, naming which.
    pub fn check_compatible(&self, stand: Option<&str>, params: &Params) -> Result<()> {
        if let (Some(ours), Some(theirs)) = (self.stand.as_deref(), stand)
            && ours != theirs
        {
            return Err(Error::Diagnose(format!(
                "the baseline is of stand {ours:?}, the recording of stand {theirs:?}"
            )));
        }
        let digest = params_digest(params);
        if digest != self.params_sha256 {
            return Err(Error::Diagnose(format!(
                "the baseline was diagnosed with another parameter file (SHA-256 {}, this one {}): \
                 diagnose with the baseline's parameter file, or save a new baseline",
                short(&self.params_sha256),
                short(&digest)
            )));
        }
        Ok(())
    }

    /// The accepted value of `q` for a series.
    pub fn quantity(&self, q: Quantity, accumulator: bool) -> Option<&BaselineQuantity> {
        self.quantities
            .iter()
            .find(|b| b.key == q.key() && b.accumulator == accumulator)
    }

    /// The quantities of `d` that moved beyond their tolerance and `k` standard errors, as
    /// messages (`P0 5.00 MPa, baseline 8.00 +- 0.02 MPa: moved -37.5 %`).
    pub fn drift(&self, d: &RunDiagnosis, k: f64) -> Vec<String> {
        let mut out = Vec::new();
        for f in &d.findings {
            let (Some(est), Some(b)) = (f.estimate, self.quantity(f.quantity, d.accumulator))
            else {
                continue;
            };
            let moved = est - b.estimate;
            let se = (b.se.powi(2) + f.se.unwrap_or(0.0).powi(2)).sqrt();
            let rel = moved / b.estimate;
            if rel.abs() > f.quantity.baseline_tolerance() && moved.abs() > k * se {
                let (e, unit) = f.quantity.display(est);
                let (be, _) = f.quantity.display(b.estimate);
                let (bse, _) = f.quantity.display(b.se);
                out.push(format!(
                    "{} {e:.4} {unit}, baseline {be:.4} +- {bse:.4} {unit}: moved {:+.1} % (tolerance {:.0} %, {:.1} standard errors)",
                    f.quantity.key(),
                    rel * 100.0,
                    f.quantity.baseline_tolerance() * 100.0,
                    moved.abs() / se.max(f64::MIN_POSITIVE)
                ));
            }
        }
        out
    }
}

fn short(digest: &str) -> &str {
    &digest[..digest.len().min(12)]
}

impl Nominal for Baseline {
    fn nominal(&self, q: Quantity, accumulator: bool) -> Option<f64> {
        self.quantity(q, accumulator).map(|b| b.estimate)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Finding, Verdict};
    use super::*;

    fn diagnosis(accumulator: bool, p0: f64, se: f64) -> RunDiagnosis {
        let q = Quantity::Precharge;
        RunDiagnosis {
            path: "run.mcap".into(),
            accumulator,
            cycles: 11,
            findings: vec![Finding {
                quantity: q,
                key: q.key(),
                unit: q.unit(),
                estimate: Some(p0),
                se: Some(se),
                nominal: Some(8e6),
                verdict: Verdict::Ok,
                rule: String::new(),
                evidence: String::new(),
                action: String::new(),
            }],
        }
    }

    #[test]
    fn the_gate_needs_both_the_tolerance_and_k_standard_errors() -> Result<()> {
        let params = Params::lv184a10()?;
        // Two accepted runs, 8.00 and 8.02 MPa (se 0.02 each): mean 8.01, scatter SD
        // 0.01414, se = max(0.01414, 0.02) / sqrt(2) = 0.01414 MPa.
        let runs = [
            (diagnosis(true, 8.00e6, 2e4), "a".repeat(64)),
            (diagnosis(true, 8.02e6, 2e4), "b".repeat(64)),
        ];
        let b = Baseline::from_diagnoses(&runs, Some("LV-184A-10".into()), &params);
        let q = b
            .quantity(Quantity::Precharge, true)
            .expect("P0 with the accumulator");
        assert!(
            (q.estimate - 8.01e6).abs() < 1.0 && (q.se - 1.41421e4).abs() < 1.0,
            "{q:?}"
        );
        assert!(b.quantity(Quantity::Precharge, false).is_none());
        let back: Baseline = toml::from_str(&b.to_toml_string()).expect("reads back");
        assert_eq!(back, b);
        // 5.00 MPa: -37.6 %, far beyond 5 % and 3 se.
        let moved = b.drift(&diagnosis(true, 5.0e6, 1e4), DEFAULT_K);
        assert_eq!(moved.len(), 1, "{moved:?}");
        assert!(
            moved[0].starts_with("P0 5.0000 MPa, baseline 8.0100 +- 0.0141 MPa: moved -37.6 %"),
            "{}",
            moved[0]
        );
        // 8.3 MPa: +3.6 %, many se but inside the 5 % tolerance: passes.
        assert!(b.drift(&diagnosis(true, 8.3e6, 1e4), DEFAULT_K).is_empty());
        // 7.5 MPa with a se of 0.5 MPa: -6.4 %, but 1 se: passes.
        assert!(b.drift(&diagnosis(true, 7.5e6, 5e5), DEFAULT_K).is_empty());
        // The other series has no baseline for it: nothing to compare.
        assert!(b.drift(&diagnosis(false, 5.0e6, 1e4), DEFAULT_K).is_empty());
        Ok(())
    }

    #[test]
    fn a_baseline_of_another_stand_or_parameter_file_is_refused_naming_which() -> Result<()> {
        let params = Params::lv184a10()?;
        let b = Baseline::from_diagnoses(
            &[(diagnosis(true, 8e6, 2e4), "a".repeat(64))],
            Some("LV-184A-10".into()),
            &params,
        );
        b.check_compatible(Some("LV-184A-10"), &params)?;
        b.check_compatible(None, &params)?;
        let e = b
            .check_compatible(Some("stand 2"), &params)
            .expect_err("stand");
        assert!(e.to_string().contains("\"stand 2\""), "{e}");
        let mut other = params.clone();
        other.set("P0", 7e6)?;
        let e = b
            .check_compatible(Some("LV-184A-10"), &other)
            .expect_err("params");
        assert!(e.to_string().contains("another parameter file"), "{e}");
        Ok(())
    }
}

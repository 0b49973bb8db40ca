//! The stand's condition from its recordings, each verdict with the numbers that decided
//! it, the rule and what to do (`hydrobench diagnose`, the report's "Condition of the
//! stand", `hydrobench check --baseline`).
//!
//! Per run (one series: with or without the accumulator):
//! - **seals**: the log decrement of the ringing after each stop (the paper's measure,
//!   [`crate::cycles::Cycle::log_decrement`]) with its spread and period; ALARM at or below
//!   the paper's repair limit [`SEAL_WEAR_LOG_DECREMENT`] (0.533), WARN below
//!   [`SEAL_WARN_FACTOR`] x 0.533 (~0.613: worn enough to plan the repair), else OK. The
//!   fitted viscous friction `c_visc` is shown beside it as evidence. With the accumulator
//!   its damper damps the ringing (the paper's point), so there the decrement is evidence
//!   only (INFO) and the seals show in the friction, which `check --baseline` compares.
//! - **leakage** `a_y`: from the boom's creep in the holds ([`leakage`], no fit): OK up to
//!   2 x nominal, WARN up to 4 x, ALARM above.
//! - with the accumulator, **precharge** `P0` (with V0 fixed) and the damper's effective
//!   bore `d_ak`: by a fit of the paper's model (free P0, d_ak, c_visc; a_y fixed at the
//!   creep estimate, which the fit alone confuses with P0; P0 bounded by the lowest
//!   accumulator pressure recorded, as the gas is never below its precharge while the
//!   accumulator holds oil). P0: OK within 10 % of nominal, WARN within 20 %, ALARM beyond;
//!   d_ak: OK within 15 %, WARN within 30 %, ALARM beyond.
//!
//! "Nominal" is the parameter file's value, or a baseline's estimate ([`baseline`]). A
//! quantity the data cannot tell (fewer holds at rest, a fitted parameter at a bound or
//! without a standard error, fewer than 3 ringing stops) gets [`Verdict::Unknown`] with the
//! reason, never a verdict. What it cannot see: a leak across the piston to the rod side
//! (the model's a_y is to tank), the rod side's seals, anything in the pump; V0 and P0
//! apart (the recordings never empty the accumulator, so only V0 P0^(1/k) shows: V0 is held
//! at its nominal value).

use std::path::Path;

use hydrobench_model::bench::SEAL_WEAR_LOG_DECREMENT;
use hydrobench_model::fit::{FitOptions, FittedParameter, fit};
use hydrobench_model::params::Params;
use hydrobench_model::trace::{P_ACCUMULATOR_MPA, P_PISTON_MPA, PHI_RAD, Role};
use serde::Serialize;

use crate::analysis::{Options, RunResult, analyse_loaded_run};
use crate::load::LoadedRun;
use crate::replay::{ReplayCycles, replay_cycles};
use crate::timings::Timings;
use crate::{Error, Result};

pub mod baseline;
pub mod leakage;

/// A WARN band above the seal repair limit: decrements below this factor x 0.533 warn.
pub const SEAL_WARN_FACTOR: f64 = 1.15;
/// Fewest stops with a log decrement for a seal verdict.
pub const MIN_RINGING_STOPS: usize = 3;

/// A verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "UPPERCASE")]
pub enum Verdict {
    /// Within its tolerance.
    Ok,
    /// Evidence only (no rule judges it alone; the baseline check compares it).
    Info,
    /// The data cannot tell (the reason is in the evidence).
    Unknown,
    /// Near its limit: plan the maintenance.
    Warn,
    /// Beyond its limit: repair.
    Alarm,
}

impl Verdict {
    /// As printed.
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Ok => "OK",
            Verdict::Info => "INFO",
            Verdict::Unknown => "UNKNOWN",
            Verdict::Warn => "WARN",
            Verdict::Alarm => "ALARM",
        }
    }
}

/// What a finding is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Log decrement of the ringing after a stop (seals).
    LogDecrement,
    /// Viscous friction c_visc \[N m s/rad\] (fitted).
    Friction,
    /// Leakage coefficient a_y \[m^3/(s Pa)\].
    Leakage,
    /// Accumulator precharge P0 \[Pa\].
    Precharge,
    /// Damper's effective bore d_ak \[m\].
    DamperBore,
}

impl Quantity {
    /// Every quantity, in the order reported.
    pub const ALL: [Quantity; 5] = [
        Quantity::LogDecrement,
        Quantity::Friction,
        Quantity::Leakage,
        Quantity::Precharge,
        Quantity::DamperBore,
    ];

    /// Its key (JSON, baseline files, `check --baseline` messages).
    pub fn key(self) -> &'static str {
        match self {
            Quantity::LogDecrement => "log_decrement",
            Quantity::Friction => "c_visc",
            Quantity::Leakage => "a_y",
            Quantity::Precharge => "P0",
            Quantity::DamperBore => "d_ak",
        }
    }

    /// The quantity of `key`.
    pub fn from_key(key: &str) -> Option<Quantity> {
        Quantity::ALL.into_iter().find(|q| q.key() == key)
    }

    /// What it tells, for people.
    pub fn meaning(self) -> &'static str {
        match self {
            Quantity::LogDecrement => "seals: log decrement of the ringing after a stop",
            Quantity::Friction => "seals: viscous friction of the boom (fitted)",
            Quantity::Leakage => "leakage of the piston-side line (from the creep in holds)",
            Quantity::Precharge => "accumulator precharge P0 (fitted, V0 fixed)",
            Quantity::DamperBore => "damper's effective bore d_ak (fitted)",
        }
    }

    /// SI unit.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::LogDecrement => "1",
            Quantity::Friction => "N m s/rad",
            Quantity::Leakage => "m^3/(s Pa)",
            Quantity::Precharge => "Pa",
            Quantity::DamperBore => "m",
        }
    }

    /// The value in the unit it is printed in, with that unit: MPa, mm, L/(min MPa).
    pub fn display(self, si: f64) -> (f64, &'static str) {
        match self {
            Quantity::LogDecrement => (si, ""),
            Quantity::Friction => (si / 1e3, "kN m s/rad"),
            Quantity::Leakage => (si * 1e6 * 6e4, "L/(min MPa)"),
            Quantity::Precharge => (si / 1e6, "MPa"),
            Quantity::DamperBore => (si * 1e3, "mm"),
        }
    }

    /// How far a rerun may move it from a baseline before `check --baseline` fails
    /// (relative), besides the k standard errors ([`baseline`]).
    pub fn baseline_tolerance(self) -> f64 {
        match self {
            Quantity::LogDecrement => 0.20,
            Quantity::Friction => 0.30,
            Quantity::Leakage => 0.50,
            Quantity::Precharge => 0.05,
            Quantity::DamperBore => 0.10,
        }
    }
}

/// One quantity of one run, judged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// What.
    pub quantity: Quantity,
    /// Its key ([`Quantity::key`]).
    pub key: &'static str,
    /// SI unit of `estimate`, `se`, `nominal`.
    pub unit: &'static str,
    /// The estimate (`None` when the data cannot tell).
    pub estimate: Option<f64>,
    /// Its standard error.
    pub se: Option<f64>,
    /// The value it is judged against (parameter file or baseline).
    pub nominal: Option<f64>,
    /// The verdict.
    pub verdict: Verdict,
    /// The rule applied.
    pub rule: String,
    /// The numbers that decided it.
    pub evidence: String,
    /// What to do.
    pub action: String,
}

/// The condition of the stand from one recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunDiagnosis {
    /// The recording.
    pub path: String,
    /// Whether the accumulator was connected.
    pub accumulator: bool,
    /// Cycles in the recording.
    pub cycles: usize,
    /// The findings, in [`Quantity::ALL`] order (those that apply to the series).
    pub findings: Vec<Finding>,
}

impl RunDiagnosis {
    /// The worst verdict (Info and Unknown rank below Warn).
    pub fn worst(&self) -> Verdict {
        self.findings
            .iter()
            .map(|f| f.verdict)
            .max()
            .unwrap_or(Verdict::Ok)
    }

    /// The finding of `q`.
    pub fn finding(&self, q: Quantity) -> Option<&Finding> {
        self.findings.iter().find(|f| f.quantity == q)
    }
}

/// The values findings are judged against: the parameter file's, or a baseline's per
/// series.
pub trait Nominal {
    /// The nominal value of `q` for a run with (`true`) or without the accumulator.
    fn nominal(&self, q: Quantity, accumulator: bool) -> Option<f64>;
}

impl Nominal for Params {
    fn nominal(&self, q: Quantity, _accumulator: bool) -> Option<f64> {
        match q {
            Quantity::LogDecrement | Quantity::Friction => None,
            Quantity::Leakage => Some(self.a_y),
            Quantity::Precharge => Some(self.p0),
            Quantity::DamperBore => Some(self.d_ak),
        }
    }
}

/// Diagnoses one loaded recording with the model `params` and the nominal values of
/// `nominal` (see the module docs).
///
/// Errors (bad input, each naming what is missing): a damaged recording, no cycle, a
/// missing role (angle, piston-side pressure, valve command; the accumulator pressure with
/// the accumulator), the accumulator undecidable.
pub fn diagnose_run(
    run: &LoadedRun,
    params: &Params,
    nominal: &dyn Nominal,
) -> Result<RunDiagnosis> {
    let opts = Options {
        params: params.clone(),
        ..Options::new(Vec::new())?
    };
    let result = analyse_loaded_run(run, &opts)?;
    diagnose_analysed(run, &result, params, nominal)
}

/// [`diagnose_run`] for a run already analysed (`result`, its segments and cycles with the
/// default cycle options): the report and the catalog pass theirs instead of analysing the
/// run again.
pub fn diagnose_analysed(
    run: &LoadedRun,
    result: &RunResult,
    params: &Params,
    nominal: &dyn Nominal,
) -> Result<RunDiagnosis> {
    refuse_damaged(run)?;
    let replay = replay_cycles(run, &result.segments, None, None)?;
    diagnose_replayed(run, result, &replay, params, nominal)
}

/// A damaged recording's cycles are incomplete: diagnose judges none of them.
fn refuse_damaged(run: &LoadedRun) -> Result<()> {
    match &run.damage {
        Some(damage) => Err(Error::Diagnose(format!(
            "damaged recording ({damage}): its cycles are incomplete; recover it or leave it out"
        ))),
        None => Ok(()),
    }
}

/// [`diagnose_analysed`] for a run already cut into its replay cycles (`replay`, from
/// [`replay_cycles`] of `result`'s segments without a flag): the report cuts them once for
/// its model comparison and its diagnosis.
pub fn diagnose_replayed(
    run: &LoadedRun,
    result: &RunResult,
    replay: &ReplayCycles,
    params: &Params,
    nominal: &dyn Nominal,
) -> Result<RunDiagnosis> {
    refuse_damaged(run)?;
    let accumulator = replay.decision.accumulator.is_connected();
    let trace = &run.trace;
    let column = |name: &str| {
        trace
            .column(name)
            .filter(|c| c.iter().any(|x| x.is_finite()))
            .ok_or_else(|| {
                let role = Role::ALL
                    .iter()
                    .find(|r| r.column() == name)
                    .map_or(name.to_owned(), |r| r.key().to_owned());
                Error::Diagnose(format!(
                    "no {name} samples (stand.toml role {role}): diagnose needs the boom \
                     angle, the piston-side pressure and the valve command, and the \
                     accumulator pressure with the accumulator"
                ))
            })
    };
    let phi = column(PHI_RAD)?;
    let p = column(P_PISTON_MPA)?;
    let p_acc = if accumulator {
        Some(column(P_ACCUMULATOR_MPA)?)
    } else {
        None
    };
    let mut findings = Vec::new();

    // Seals: the log decrement per stop.
    let decrements: Vec<f64> = result
        .cycles
        .iter()
        .filter_map(|c| c.log_decrement)
        .collect();
    let periods: Vec<f64> = result
        .cycles
        .iter()
        .filter_map(|c| c.ringing_period_s)
        .collect();
    let mut seals = seal_finding(&decrements, &periods, result.cycles.len());
    if accumulator {
        // The accumulator's damper damps the ringing: the decrement then says more about the
        // damper than about the seals, which the friction (against a baseline) judges.
        seals.verdict = Verdict::Info;
        seals.rule = format!(
            "judged in the series without the accumulator (its damper damps this ringing); \
             with it, evidence only: {}",
            seals.rule
        );
        seals.action = String::new();
    }
    findings.push(seals);

    // Leakage from the creep in the holds.
    let creep = leakage::from_holds(trace.t_s(), phi, p, &result.segments, params);
    findings.push(leakage_finding(
        &creep,
        nominal.nominal(Quantity::Leakage, accumulator),
    ));

    // The fit: c_visc always; P0 and d_ak with the accumulator.
    let mut model = params.clone();
    if let Some(a_y) = creep.a_y.filter(|a| *a > 0.0) {
        model.widen_bounds("a_y", a_y)?;
        model.set("a_y", a_y)?;
    }
    let mut free = vec!["c_visc"];
    if let Some(pa) = p_acc {
        let lowest = pa
            .iter()
            .copied()
            .filter(|x| x.is_finite())
            .fold(f64::INFINITY, f64::min);
        // The gas is at or above its precharge while the accumulator holds oil.
        model.narrow_bounds("P0", f64::NEG_INFINITY, 0.99 * lowest * 1e6)?;
        free.extend(["P0", "d_ak"]);
    }
    let report = fit(&model, &replay.cycles, &FitOptions::new(&free), &mut |_| {})?;
    let get = |key: &str| report.parameters.iter().find(|p| p.name == key);
    if let Some(c) = get("c_visc") {
        let mut f = fitted_finding(Quantity::Friction, c, None, &[]);
        f.verdict = match f.verdict {
            Verdict::Unknown => Verdict::Unknown,
            _ => Verdict::Info,
        };
        f.rule =
            "evidence for the seals (no limit of its own); check --baseline compares it".into();
        f.action = String::new();
        findings.push(f);
    }
    if accumulator {
        if let Some(p0) = get("P0") {
            findings.push(fitted_finding(
                Quantity::Precharge,
                p0,
                nominal.nominal(Quantity::Precharge, accumulator),
                &[(0.10, 0.20)],
            ));
        }
        if let Some(d) = get("d_ak") {
            findings.push(fitted_finding(
                Quantity::DamperBore,
                d,
                nominal.nominal(Quantity::DamperBore, accumulator),
                &[(0.15, 0.30)],
            ));
        }
    }
    findings.sort_by_key(|f| f.quantity);
    Ok(RunDiagnosis {
        path: run.path.display().to_string(),
        accumulator,
        cycles: result.cycles.len(),
        findings,
    })
}

/// [`diagnose_run`] against `baseline` when one is given (refusing a baseline of another
/// stand or parameter file), else against the parameter file's nominal values.
pub fn diagnose_with(
    run: &LoadedRun,
    params: &Params,
    baseline: Option<&baseline::Baseline>,
) -> Result<RunDiagnosis> {
    timed_diagnosis(run, params, baseline, &mut Timings::default())
}

/// [`diagnose_with`], its stages (cycles, fits) timed into `timings`.
fn timed_diagnosis(
    run: &LoadedRun,
    params: &Params,
    baseline: Option<&baseline::Baseline>,
    timings: &mut Timings,
) -> Result<RunDiagnosis> {
    if let Some(b) = baseline {
        b.check_compatible(
            run.metadata
                .get(hydrobench_model::bench::key::STAND)
                .map(String::as_str),
            params,
        )?;
    }
    let nominal: &dyn Nominal = match baseline {
        Some(b) => b,
        None => params,
    };
    let opts = Options {
        params: params.clone(),
        ..Options::new(Vec::new())?
    };
    let result = timings.time("cycles", || analyse_loaded_run(run, &opts))?;
    timings.time("fits", || diagnose_analysed(run, &result, params, nominal))
}

/// Loads the recording at `path` and diagnoses it ([`diagnose_with`]); the stages (load,
/// cycles, fits) timed into `timings`. Errors name the file.
pub fn diagnose_path(
    path: &Path,
    params: &Params,
    baseline: Option<&baseline::Baseline>,
    timings: &mut Timings,
) -> Result<(LoadedRun, RunDiagnosis)> {
    let run = timings.time("load", || {
        crate::load::load_recording(path, &crate::load::LoadOptions::default())
    })?;
    let d =
        timed_diagnosis(&run, params, baseline, timings).map_err(|e| Error::in_file(path, e))?;
    Ok((run, d))
}

/// Diagnoses the recording at `path` ([`crate::load::load_recording`], then
/// [`diagnose_run`]).
pub fn diagnose_file(path: &Path, params: &Params, nominal: &dyn Nominal) -> Result<RunDiagnosis> {
    let run = crate::load::load_recording(path, &crate::load::LoadOptions::default())?;
    diagnose_run(&run, params, nominal)
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, var.sqrt())
}

fn seal_finding(decrements: &[f64], periods: &[f64], cycles: usize) -> Finding {
    let limit = SEAL_WEAR_LOG_DECREMENT;
    let warn = SEAL_WARN_FACTOR * limit;
    let rule = format!(
        "ALARM at or below {limit} (the paper's repair limit), WARN below {warn:.3} ({SEAL_WARN_FACTOR} x {limit}), mean over the stops"
    );
    let q = Quantity::LogDecrement;
    if decrements.len() < MIN_RINGING_STOPS {
        return Finding {
            quantity: q,
            key: q.key(),
            unit: q.unit(),
            estimate: None,
            se: None,
            nominal: Some(limit),
            verdict: Verdict::Unknown,
            rule,
            evidence: format!(
                "{} of {cycles} stops ring enough for a log decrement (fewer than {MIN_RINGING_STOPS})",
                decrements.len()
            ),
            action: "record a run with full stops after the lifts".into(),
        };
    }
    let (m, sd) = mean_sd(decrements);
    let se = sd / (decrements.len() as f64).sqrt();
    let (lo, hi) = decrements
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let period = if periods.is_empty() {
        String::new()
    } else {
        let (pm, psd) = mean_sd(periods);
        format!(", period {pm:.3} +- {psd:.3} s")
    };
    let (verdict, action) = if m <= limit {
        (
            Verdict::Alarm,
            "seals worn: repair the boom cylinder's seals (paper: decrement at or below 0.533)",
        )
    } else if m < warn {
        (
            Verdict::Warn,
            "seals near the repair limit: plan the seal change, diagnose again soon",
        )
    } else {
        (Verdict::Ok, "")
    };
    Finding {
        quantity: q,
        key: q.key(),
        unit: q.unit(),
        estimate: Some(m),
        se: Some(se),
        nominal: Some(limit),
        verdict,
        rule,
        evidence: format!(
            "mean {m:.3} +- {se:.3} (SD {sd:.3}, {lo:.3}..{hi:.3}) over {} of {cycles} stops{period}",
            decrements.len()
        ),
        action: action.into(),
    }
}

fn leakage_finding(c: &leakage::CreepLeakage, nominal: Option<f64>) -> Finding {
    let q = Quantity::Leakage;
    let rule = "OK up to 2 x nominal, WARN up to 4 x, ALARM above".to_owned();
    let base = Finding {
        quantity: q,
        key: q.key(),
        unit: q.unit(),
        estimate: c.a_y,
        se: c.se,
        nominal,
        verdict: Verdict::Unknown,
        rule,
        evidence: String::new(),
        action: String::new(),
    };
    let (Some(a), Some(se), Some(nom)) = (c.a_y, c.se, nominal) else {
        return Finding {
            evidence: format!(
                "{} holds at rest (needs {}), {} holds ringing or moving",
                c.stretches.len(),
                leakage::MIN_STRETCHES,
                c.not_at_rest
            ),
            action: "record a run with holds of at least 1 s at rest (with the accumulator the boom rests between moves)".into(),
            ..base
        };
    };
    let (shown, unit) = q.display(a);
    let ratio = a / nom;
    let (verdict, action) = if ratio > 4.0 {
        (
            Verdict::Alarm,
            "internal leakage: check the directional valve and the cylinder's piston seal for bypass",
        )
    } else if ratio > 2.0 {
        (
            Verdict::Warn,
            "leakage above nominal: watch it, check the valve's spool",
        )
    } else {
        (Verdict::Ok, "")
    };
    Finding {
        verdict,
        evidence: format!(
            "{a:.3e} +- {se:.1e} m^3/(s Pa) ({shown:.3} {unit}), {ratio:.2} x nominal {nom:.3e}, from {} holds at rest ({} left out: not at rest)",
            c.stretches.len(),
            c.not_at_rest
        ),
        action: action.into(),
        ..base
    }
}

/// A fitted parameter judged by |estimate - nominal| / nominal against `bands` (OK up to
/// the first, WARN up to the second, ALARM beyond); Unknown when the fit could not tell it
/// (no standard error) or it sits on a bound.
fn fitted_finding(
    q: Quantity,
    p: &FittedParameter,
    nominal: Option<f64>,
    bands: &[(f64, f64)],
) -> Finding {
    let (shown, unit) = q.display(p.estimate);
    let rule = match bands.first() {
        Some((ok, warn)) => format!(
            "OK within {:.0} % of nominal, WARN within {:.0} %, ALARM beyond",
            ok * 100.0,
            warn * 100.0
        ),
        None => String::new(),
    };
    let mut f = Finding {
        quantity: q,
        key: q.key(),
        unit: q.unit(),
        estimate: Some(p.estimate),
        se: p.standard_error,
        nominal,
        verdict: Verdict::Unknown,
        rule,
        evidence: String::new(),
        action: String::new(),
    };
    let Some(se) = p.standard_error.filter(|_| !p.at_bound) else {
        f.evidence = format!(
            "fit: {shown:.4} {unit} {}: the data cannot tell it",
            if p.at_bound {
                format!("on its bound [{:.4e}, {:.4e}]", p.min, p.max)
            } else {
                "without a standard error (cannot be told apart from the other unknowns)".into()
            }
        );
        f.estimate = None;
        f.action = "diagnose more cycles, or a run that exercises it".into();
        return f;
    };
    let (se_shown, _) = q.display(se);
    let Some((nom, &(ok, warn))) = nominal.zip(bands.first()) else {
        f.verdict = Verdict::Info;
        f.evidence = format!("fit: {shown:.4} +- {se_shown:.4} {unit}");
        return f;
    };
    let (nom_shown, _) = q.display(nom);
    let moved = (p.estimate - nom) / nom;
    f.verdict = if moved.abs() <= ok {
        Verdict::Ok
    } else if moved.abs() <= warn {
        Verdict::Warn
    } else {
        Verdict::Alarm
    };
    f.evidence = format!(
        "fit: {shown:.4} +- {se_shown:.4} {unit}, nominal {nom_shown:.4} {unit}: {:+.1} %",
        moved * 100.0
    );
    f.action = match (q, f.verdict) {
        (_, Verdict::Ok) => String::new(),
        (Quantity::Precharge, _) if moved < 0.0 => {
            "precharge lost: check the accumulator's gas side (valve, bladder) and recharge to nominal".into()
        }
        (Quantity::Precharge, _) => "precharge above nominal: check the charging record".into(),
        (Quantity::DamperBore, _) if moved < 0.0 => {
            "damper restricted: clean or replace the damper (throttle) between accumulator and line".into()
        }
        (Quantity::DamperBore, _) => "damper wider than nominal: check the damper insert".into(),
        _ => String::new(),
    };
    f
}

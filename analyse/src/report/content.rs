//! The analysis mapped into the report's plain data, one field each where the analysis has
//! the same quantity: runs, cycles, energies, flags, Table 1, Table 2, the residuals, the
//! condition of the stand; and the figures each part adds (as jobs, drawn later).

use std::path::Path;

use hydrobench_model::bench::{Accumulator, METADATA_DIGITS, key, long_decimal};
use hydrobench_reports::{
    ConditionRow, CycleEnergy, CycleRow, Flag, Lang, PhaseKind, Report, ResidualPhase, ResidualRow,
    RunMeta, RunPlot, SealWear, Table1, Table2, Xy, figures, labels,
};

use super::figures::Jobs;
use super::step;
use crate::Result;
use crate::analysis::{Analysis, RunResult};
use crate::cycles::Phase;
use crate::diagnose::RunDiagnosis;
use crate::load::LoadedRun;
use crate::replay::RunComparison;
use crate::residuals;

/// Run metadata, per-cycle peaks, energies, flags and one pressure figure per run.
/// `seal_wear_limit` is the decrement limit the analysis flagged the cycles with.
pub(super) fn fill_runs<'a>(
    report: &mut Report,
    jobs: &mut Jobs<'a>,
    analysis: &'a Analysis,
    loaded: &'a [LoadedRun],
    seal_wear_limit: f64,
) {
    let (lang, unit) = (jobs.lang, jobs.unit);
    let l = labels(lang);
    for (run, data) in analysis.runs.iter().zip(loaded) {
        let series = series_label(run);
        let name = file_name(&run.name);
        report.runs.push(RunMeta {
            name: name.clone(),
            series: series.clone(),
            cycles: run.cycles.len(),
            metadata: run
                .metadata
                .iter()
                .map(|(k, v)| (k.clone(), metadata_for_people(k, v, lang)))
                .collect(),
        });
        let mut peaks = Vec::with_capacity(run.cycles.len());
        for c in &run.cycles {
            peaks.push(hydrobench_reports::Peak {
                t_s: c.t_peak_s,
                p_mpa: c.peak_piston_mpa,
            });
            report.cycles.push(CycleRow {
                series: series.clone(),
                run: name.clone(),
                cycle: c.cycle as u32,
                peak_mpa: c.peak_piston_mpa,
            });
            if series == "with" {
                report.energy.push(CycleEnergy {
                    cycle: c.cycle as u32,
                    lift_j: c.cylinder_energy_kj * 1e3,
                    stored_j: c.accumulator_stored_kj.unwrap_or(f64::NAN) * 1e3,
                    returned_j: c.accumulator_returned_kj.unwrap_or(f64::NAN) * 1e3,
                    delivered_j: c.accumulator_delivered_kj.unwrap_or(f64::NAN) * 1e3,
                });
            }
            if let (true, Some(d)) = (c.seal_wear, c.log_decrement) {
                let seal = SealWear {
                    log_decrement: d,
                    worn: c.seal_wear,
                    limit: seal_wear_limit,
                };
                let mut flag = Flag::seal_wear(seal, lang);
                flag.quantity = format!("{}: {name}, {} {}", flag.quantity, l.flags.cycle, c.cycle);
                report.flags.push(flag);
            }
        }
        // The analysis' own segments (its options), not a second segmentation.
        let phases: Vec<hydrobench_reports::Phase> = run
            .segments
            .iter()
            .map(|s| hydrobench_reports::Phase {
                t_start_s: s.t_start_s,
                t_end_s: s.t_end_s,
                kind: match s.phase {
                    Phase::Lift => PhaseKind::Lift,
                    Phase::Lower => PhaseKind::Lower,
                    Phase::Hold => PhaseKind::Hold,
                },
            })
            .collect();
        jobs.push(format!("{} {name}", l.captions.run), move || {
            let plot = RunPlot::from_trace(&name, &data.trace, &phases, &peaks)?;
            figures::run_pressures_in(&plot, lang, unit)
        });
    }
}

/// Table 1 per series, the ratio, the share, the peak box plots and the energy figure.
pub(super) fn fill_series(
    report: &mut Report,
    jobs: &mut Jobs<'_>,
    analysis: &Analysis,
    relief_mpa: Option<f64>,
) {
    let (lang, unit) = (jobs.lang, jobs.unit);
    let find = |a: Accumulator| {
        analysis
            .series
            .iter()
            .find(|s| s.name.accumulator() == Some(a))
    };
    if let (Some(off), Some(on)) = (find(Accumulator::Off), find(Accumulator::On)) {
        if let (Some(a), Some(b)) = (&off.table1, &on.table1) {
            report.table1 = Some(Table1 {
                without: a.clone(),
                with: b.clone(),
            });
        }
        report.accumulator_energy_share = on.mean_accumulator_share;
    }
    if let Some(c) = &analysis.comparison {
        report.peak_ratio = Some(c.peaks.ratio_of_means);
    }
    let max_peak = report
        .cycles
        .iter()
        .map(|c| c.peak_mpa)
        .fold(f64::NAN, f64::max);
    if let (true, Some(relief)) = (max_peak.is_finite(), relief_mpa) {
        report
            .flags
            .push(Flag::relief_valve_in(max_peak, relief, lang, unit));
    }
    let peaks = |s: &str| -> Vec<f64> {
        report
            .cycles
            .iter()
            .filter(|c| c.series == s)
            .map(|c| c.peak_mpa)
            .collect()
    };
    let (without, with) = (peaks("without"), peaks("with"));
    let captions = &labels(lang).captions;
    if !without.is_empty() && !with.is_empty() {
        jobs.push(captions.peaks, move || {
            figures::peak_boxplots_in(&without, &with, lang, unit)
        });
    }
    if !report.energy.is_empty() {
        let energy = report.energy.clone();
        jobs.push(captions.energy, move || {
            figures::energy_per_cycle(&energy, lang)
        });
    }
}

/// Model vs experiment: Table 2 over all runs, the residuals by phase, an overlay and a
/// scatter.
pub(super) fn fill_comparison<'a>(
    report: &mut Report,
    jobs: &mut Jobs<'a>,
    compared: &[(&'a LoadedRun, &'a RunComparison)],
) -> Result<()> {
    let (lang, unit) = (jobs.lang, jobs.unit);
    let (mut measured, mut simulated) = (Vec::new(), Vec::new());
    for (_, c) in compared {
        measured.extend_from_slice(&c.measured_mpa);
        simulated.extend_from_slice(&c.simulated_mpa);
    }
    if measured.len() < 3 {
        return Ok(());
    }
    let t2: Table2 = crate::stats::regression(&measured, &simulated)
        .map_err(step("Table 2 of model vs experiment"))?;
    report.table2 = Some(t2.clone());
    let mut sums = residuals::Residuals::default();
    for (run, c) in compared {
        sums.add(&residuals::by_phase(
            &run.trace,
            &c.t_s,
            &c.measured_mpa,
            &c.simulated_mpa,
        ));
    }
    report.residuals = residuals::Phase::ALL
        .iter()
        .zip([
            ResidualPhase::Lift,
            ResidualPhase::Ringing,
            ResidualPhase::Lowering,
            ResidualPhase::Hold,
        ])
        .filter(|(p, _)| sums.get(**p).n > 0)
        .map(|(&p, phase)| {
            let s = sums.get(p);
            ResidualRow {
                phase,
                samples: s.n,
                rms_mpa: s.rms(),
                mean_mpa: s.mean(),
                share: sums.share(p),
            }
        })
        .collect();
    let captions = &labels(lang).captions;
    if let Some(&(run, c)) = compared.last() {
        let caption = format!(
            "{} {}",
            captions.overlay,
            run.path
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        );
        jobs.push(caption, move || {
            figures::model_vs_experiment_in(
                Xy::new(&c.t_s, &c.simulated_mpa),
                Xy::new(&c.t_s, &c.measured_mpa),
                lang,
                unit,
            )
        });
    }
    jobs.push(captions.scatter, move || {
        figures::regression_scatter_in(&measured, &simulated, &t2, lang, unit)
    });
    Ok(())
}

/// The condition of the stand of one run (the file `name`): `hydrobench diagnose`'s
/// findings as the report's rows.
pub(super) fn condition_rows(name: &str, d: &RunDiagnosis) -> Vec<ConditionRow> {
    d.findings
        .iter()
        .map(|f| ConditionRow {
            run: name.to_owned(),
            accumulator: d.accumulator,
            quantity: f.key.to_owned(),
            estimate: f.estimate,
            se: f.se,
            nominal: f.nominal,
            unit: f.unit.to_owned(),
            verdict: f.verdict.label().to_owned(),
            rule: f.rule.clone(),
            evidence: f.evidence.clone(),
            action: f.action.clone(),
        })
        .collect()
}

/// "without" / "with" from the run's series (its accumulator metadata), else the series
/// name.
fn series_label(run: &RunResult) -> String {
    match run.series.accumulator() {
        Some(Accumulator::Off) => "without".into(),
        Some(Accumulator::On) => "with".into(),
        None => run.series.to_string(),
    }
}

fn file_name(path: &str) -> String {
    Path::new(path)
        .file_name()
        .map_or_else(|| path.to_owned(), |n| n.to_string_lossy().into_owned())
}

/// A run-metadata value as people read it: the recording's Unix times in ns as UTC dates,
/// long decimals (a noise level computed in radians, say) to 4 significant digits; the
/// file keeps the exact text.
pub fn metadata_for_people(key: &str, value: &str, lang: Lang) -> String {
    if [key::RECORDING_STARTED_UNIX_NS, key::TRACE_ORIGIN_NS].contains(&key)
        && let Ok(ns) = value.parse::<i128>()
    {
        let (date, time) = crate::catalog::utc(ns);
        return format!("{date} {time} UTC");
    }
    match long_decimal(value) {
        Some(x) => hydrobench_reports::number::significant(lang, x, METADATA_DIGITS),
        None => value.to_owned(),
    }
}

/// Current UTC time as `YYYY-MM-DD HH:MM:SS UTC` (no clock crate needed for one line).
pub(super) fn now_utc() -> String {
    let ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i128);
    let (date, time) = crate::catalog::utc(ns);
    format!("{date} {time} UTC")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_is_shown_as_dates_and_at_a_readable_precision() {
        // 1 797 498 000 s = 2026-12-17 09:00:00 UTC (date -u -d @1797498000).
        let ns = "1797498000000000000";
        for k in [key::RECORDING_STARTED_UNIX_NS, key::TRACE_ORIGIN_NS] {
            assert_eq!(
                metadata_for_people(k, ns, Lang::En),
                "2026-12-17 09:00:00 UTC"
            );
        }
        // 0.05 degree in radians.
        assert_eq!(
            metadata_for_people("noise.phi", "0.0008726646259971648", Lang::En),
            "0.0008727"
        );
        assert_eq!(
            metadata_for_people("noise.phi", "0.0008726646259971648", Lang::Ru),
            "0,0008727"
        );
        for plain in ["LV-184A-10", "250", "0.02", "on"] {
            assert_eq!(metadata_for_people("x", plain, Lang::En), plain);
        }
    }
}

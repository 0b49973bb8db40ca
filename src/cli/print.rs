//! Everything the commands print: the paper's Table 1 and Table 2 as Excel's Data Analysis
//! tool pack prints them (English, or Russian with the paper's names and a decimal comma),
//! the with/without comparison, the analysis, the report's key figures, the trend table,
//! `check`'s model comparison, `diagnose`'s findings and the `--timings` line, in aligned
//! columns where they are tables.
//!
//! Names come from the one label table (`hydrobench_reports::i18n`), numbers from the one
//! formatter (`hydrobench_reports::number::precise`: 7 significant digits, `n/a` for an
//! undefined statistic, never NaN).

use std::io::{self, Write};

use hydrobench_analyse::analysis::{Analysis, RunResult};
use hydrobench_analyse::compare::{Agreement, ModelComparison};
use hydrobench_analyse::diagnose::RunDiagnosis;
use hydrobench_analyse::report::trends::Trends;
use hydrobench_analyse::stats::{Comparison, Descriptive, Regression};
use hydrobench_analyse::timings::Timings;
use hydrobench_model::bench::key;
use hydrobench_reports::number::{fixed, precise};
use hydrobench_reports::units::PressureUnit;
use hydrobench_reports::{Lang, Report, labels};

/// Writes `rows` under `header` in columns: the first left-aligned, the others right-aligned
/// after two spaces, trailing blanks trimmed.
fn columns(out: &mut impl Write, header: &[String], rows: &[Vec<String>]) -> io::Result<()> {
    let ncol = header.len();
    let mut widths: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for row in rows {
        for (i, cell) in row.iter().enumerate().take(ncol) {
            widths[i] = widths[i].max(cell.chars().count());
        }
    }
    for row in std::iter::once(header).chain(rows.iter().map(|r| r.as_slice())) {
        let mut line = String::new();
        for (i, cell) in row.iter().enumerate() {
            let pad = widths[i] - cell.chars().count();
            if i == 0 {
                line.push_str(cell);
                line.push_str(&" ".repeat(pad));
            } else {
                line.push_str("  ");
                line.push_str(&" ".repeat(pad));
                line.push_str(cell);
            }
        }
        writeln!(out, "{}", line.trim_end())?;
    }
    Ok(())
}

/// Table 1 for named series: one row per statistic (Excel's order), one column per series;
/// the pressures (computed in MPa) in `unit`: the statistics in MPa times the factor, the
/// variance times its square, kurtosis, skewness and the count as they are.
pub fn table1(
    out: &mut impl Write,
    series: &[(String, Descriptive)],
    lang: Lang,
    unit: PressureUnit,
) -> io::Result<()> {
    let l = labels(lang);
    let mut header = vec![l.name.to_owned()];
    header.extend(series.iter().map(|(n, _)| n.clone()));
    let k = unit.per_mpa();
    // the power of the unit each row carries, in table1_rows' order
    const POWER: [i32; 14] = [1, 1, 1, 1, 1, 2, 0, 0, 1, 1, 1, 1, 0, 1];
    let values: Vec<[Option<f64>; 14]> = series
        .iter()
        .map(|(_, d)| {
            let v = [
                Some(d.mean),
                d.standard_error,
                Some(d.median),
                d.mode,
                d.standard_deviation,
                d.sample_variance,
                d.kurtosis,
                d.skewness,
                Some(d.range),
                Some(d.minimum),
                Some(d.maximum),
                Some(d.sum),
                Some(d.count as f64),
                d.confidence_level_95,
            ];
            let mut scaled = v;
            for (x, pow) in scaled.iter_mut().zip(POWER) {
                *x = x.map(|x| x * k.powi(pow));
            }
            scaled
        })
        .collect();
    let rows: Vec<Vec<String>> = l
        .stats
        .table1_rows
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let mut row = vec![unit.relabel(name, lang)];
            row.extend(values.iter().map(|v| precise(lang, v[i])));
            row
        })
        .collect();
    columns(out, &header, &rows)
}

/// Table 2 for y against x: Excel's regression statistics, ANOVA, coefficients and the
/// correlations. Russian names follow the paper (Multiple R is its "regression coefficient").
pub fn table2(
    out: &mut impl Write,
    x: &str,
    y: &str,
    r: &Regression,
    lang: Lang,
) -> io::Result<()> {
    let l = labels(lang);
    let s = &l.stats;
    let o = |v: Option<f64>| precise(lang, v);
    let n = |v: f64| o(Some(v));
    let row = |cells: &[&str]| -> Vec<String> { cells.iter().map(|c| (*c).to_owned()).collect() };
    writeln!(out, "{}: y = {y}, x = {x}\n", s.regression)?;
    let stats = vec![
        vec![s.multiple_r.to_owned(), n(r.multiple_r)],
        vec![s.r_square.to_owned(), n(r.r_squared)],
        vec![s.adjusted_r_square.to_owned(), n(r.adjusted_r_squared)],
        vec![s.standard_error.to_owned(), n(r.standard_error)],
        vec![s.observations.to_owned(), n(r.observations as f64)],
        vec![s.pearson.to_owned(), n(r.pearson)],
        vec![s.pearson_p.to_owned(), o(r.pearson_p)],
        vec![s.spearman.to_owned(), n(r.spearman)],
        vec![s.spearman_p.to_owned(), o(r.spearman_p)],
    ];
    columns(out, &row(&[l.name, l.value]), &stats)?;
    writeln!(out, "\n{}", s.anova)?;
    let ms_res = r.ss_residual / r.df_residual as f64;
    let anova = vec![
        vec![
            s.regression.to_owned(),
            "1".to_owned(),
            n(r.ss_regression),
            n(r.ss_regression),
            o(r.f),
            o(r.significance_f),
        ],
        vec![
            s.residual.to_owned(),
            r.df_residual.to_string(),
            n(r.ss_residual),
            n(ms_res),
            String::new(),
            String::new(),
        ],
        vec![
            s.total.to_owned(),
            (r.df_residual + 1).to_string(),
            n(r.ss_total),
            String::new(),
            String::new(),
            String::new(),
        ],
    ];
    let [df, ss, ms, f] = s.anova_heads;
    columns(out, &row(&["", df, ss, ms, f, s.significance_f]), &anova)?;
    writeln!(out)?;
    let coef = vec![
        vec![
            s.intercept.to_owned(),
            n(r.intercept),
            n(r.intercept_standard_error),
            o(r.intercept_t),
            o(r.intercept_p),
            n(r.intercept_lower_95),
            n(r.intercept_upper_95),
        ],
        vec![
            x.to_owned(),
            n(r.slope),
            n(r.slope_standard_error),
            o(r.slope_t),
            o(r.slope_p),
            n(r.slope_lower_95),
            n(r.slope_upper_95),
        ],
    ];
    let head = [
        "",
        s.coefficients,
        s.standard_error,
        s.t_stat,
        s.p_value,
        s.lower_95,
        s.upper_95,
    ];
    columns(out, &row(&head), &coef)
}

/// The comparison of two series (without vs with accumulator) as name/value rows; the
/// means (peak pressures, computed in MPa) in `unit`, the ratios and tests as they are.
pub fn comparison(
    out: &mut impl Write,
    a: &str,
    b: &str,
    c: &Comparison,
    lang: Lang,
    unit: PressureUnit,
) -> io::Result<()> {
    let l = labels(lang);
    let t = &l.comparison;
    let n = |v: f64| precise(lang, Some(v));
    let u = unit.symbol(lang);
    let rows = vec![
        vec![format!("{} {a}, {u}", l.mean), n(unit.from_mpa(c.mean_a))],
        vec![format!("{} {b}, {u}", l.mean), n(unit.from_mpa(c.mean_b))],
        vec![t.ratio_of_means.to_owned(), n(c.ratio_of_means)],
        vec![
            t.ratio_interval.to_owned(),
            format!(
                "{} .. {}",
                precise(lang, c.ratio_lower_95),
                precise(lang, c.ratio_upper_95)
            ),
        ],
        vec![t.welch_t.to_owned(), n(c.welch_t)],
        vec![t.welch_df.to_owned(), n(c.welch_df)],
        vec![t.welch_p.to_owned(), n(c.welch_p)],
        vec![t.anova_f.to_owned(), n(c.anova_f)],
        vec![t.anova_p.to_owned(), n(c.anova_p)],
    ];
    columns(out, &[l.name.to_owned(), l.value.to_owned()], &rows)
}

/// The column names of the cycle table: the per-cycle table's (CSV) names, not translated.
const CYCLE_COLUMNS: &str = "run  cycle  t_lift_s  peak_mpa  overshoot_mpa  rise_s  lift_s  angle_deg  p_acc_peak_mpa  log_dec  pump_kj  acc_returned_kj  acc_delivered_kj  acc_share";

/// `<run>: tare subtracted (zero of the first 2000 ms): p_piston 0.1506 MPa, p_rod ...` for
/// a run whose recording had a tare (the loader subtracted it).
fn tare_line(
    out: &mut impl Write,
    r: &RunResult,
    lang: Lang,
    unit: PressureUnit,
) -> io::Result<()> {
    if !r.metadata.contains_key(key::TARE_APPLIED) {
        return Ok(());
    }
    let zeros = hydrobench_store::tare::offsets(&r.metadata).unwrap_or_default();
    let window = r
        .metadata
        .get(key::TARE_WINDOW_MS)
        .map_or("?", String::as_str);
    let list: Vec<String> = zeros
        .iter()
        .map(|(role, z)| {
            format!(
                "{} {} {}",
                role.key(),
                precise(lang, Some(unit.from_mpa(*z))),
                unit.symbol(lang)
            )
        })
        .collect();
    writeln!(
        out,
        "{}: {} {window} ms): {}",
        r.name,
        labels(lang).analysis.tare_subtracted,
        list.join(", ")
    )
}

/// The analysis (`hydrobench analyse`) as text: the cycles, Table 1 per series, the mean energies and the
/// with/without comparison.
pub fn analysis(
    out: &mut impl Write,
    a: &Analysis,
    lang: Lang,
    unit: PressureUnit,
) -> io::Result<()> {
    let all = labels(lang);
    let l = &all.analysis;
    let n = |v: Option<f64>| precise(lang, v);
    let p = |v: Option<f64>| precise(lang, v.map(|x| unit.from_mpa(x)));
    writeln!(out, "{}\n{}", l.cycles, unit.relabel(CYCLE_COLUMNS, lang))?;
    for r in &a.runs {
        for c in &r.cycles {
            writeln!(
                out,
                "{}  {}  {}  {}  {}  {}  {}  {}  {}  {}{}  {}  {}  {}  {}",
                r.name,
                c.cycle,
                n(Some(c.t_lift_start_s)),
                p(Some(c.peak_piston_mpa)),
                p(Some(c.overshoot_mpa)),
                n(c.rise_time_s),
                n(Some(c.lift_duration_s)),
                n(Some(c.angle_range_rad.to_degrees())),
                p(c.peak_accumulator_mpa),
                n(c.log_decrement),
                if c.seal_wear { l.seal_wear_mark } else { "" },
                n(Some(c.pump_energy_kj)),
                n(c.accumulator_returned_kj),
                n(c.accumulator_delivered_kj),
                n(c.accumulator_share),
            )?;
        }
    }
    for r in &a.runs {
        tare_line(out, r, lang, unit)?;
    }
    let described: Vec<(String, Descriptive)> = a
        .series
        .iter()
        .filter_map(|s| s.table1.clone().map(|t| (s.name.to_string(), t)))
        .collect();
    if !described.is_empty() {
        writeln!(out, "\n{}", unit.relabel(l.table1_heading, lang))?;
        table1(out, &described, lang, unit)?;
    }
    writeln!(out, "\n{}", l.energy_heading)?;
    let kj = all.kj;
    for s in &a.series {
        writeln!(
            out,
            "{}: {} {} {kj}, {} {} {kj}, {} {} {kj}, {} {} {kj}, {} {}, {} {}",
            s.name,
            l.pump,
            n(s.mean_pump_energy_kj),
            l.stored,
            n(s.mean_accumulator_stored_kj),
            l.returned,
            n(s.mean_accumulator_returned_kj),
            l.delivered,
            n(s.mean_accumulator_delivered_kj),
            l.accumulator_share,
            n(s.mean_accumulator_share),
            l.seal_wear_cycles,
            s.seal_wear_cycles,
        )?;
    }
    if let Some(c) = &a.comparison {
        writeln!(out, "\n{}: {} / {}", l.peaks_compared, c.without, c.with)?;
        comparison(
            out,
            &c.without.to_string(),
            &c.with.to_string(),
            &c.peaks,
            lang,
            unit,
        )?;
        writeln!(
            out,
            "{}: {} %",
            l.pump_energy_saved,
            n(c.pump_energy_saved_pct)
        )?;
    }
    Ok(())
}

/// The figures the demo and the report print: Table 1 per series, the peak ratio, the
/// accumulator's share and the model's Table 2.
pub fn key_figures(
    out: &mut impl Write,
    analysis: &Analysis,
    report: &Report,
    lang: Lang,
) -> io::Result<()> {
    let l = &labels(lang).key_figures;
    let series: Vec<(String, Descriptive)> = analysis
        .series
        .iter()
        .filter_map(|s| s.table1.clone().map(|t| (s.name.to_string(), t)))
        .collect();
    table1(out, &series, lang, report.units)?;
    if let Some(r) = report.peak_ratio {
        writeln!(out, "{}: {}", l.peak_ratio, fixed(lang, r, 3))?;
    }
    if let Some(s) = report.accumulator_energy_share {
        writeln!(
            out,
            "{}: {} %",
            l.lift_energy_share,
            fixed(lang, s * 100.0, 1)
        )?;
    }
    if let Some(t) = &report.table2 {
        let f = |v: f64| fixed(lang, v, 4);
        writeln!(
            out,
            "{}: {} {}, {} {}, {} {}, {} {} ({} {})",
            l.model_vs_experiment,
            l.multiple_r,
            f(t.multiple_r),
            l.r_squared,
            f(t.r_squared),
            l.pearson,
            f(t.pearson),
            l.spearman,
            f(t.spearman),
            t.observations,
            l.points
        )?;
    }
    Ok(())
}

/// The trend report's per-day table (`report LAKE/`), its run count and its figures.
pub fn trend_days(out: &mut impl Write, t: &Trends, lang: Lang) -> io::Result<()> {
    let n = |v: Option<f64>| precise(lang, v);
    writeln!(
        out,
        "date  runs  cycles  peak off [MPa]  peak on [MPa]  ratio  energy share  log decrement"
    )?;
    for d in &t.days {
        writeln!(
            out,
            "{}  {}  {}  {}  {}  {}  {}  {}",
            d.date,
            d.runs,
            d.cycles,
            n(d.mean_peak_off_mpa),
            n(d.mean_peak_on_mpa),
            n(d.peak_ratio),
            n(d.mean_energy_share),
            n(d.mean_log_decrement)
        )?;
    }
    writeln!(
        out,
        "{} runs ({} failed, not drawn); no precharge estimate: the catalog has no diagnosis yet",
        t.runs, t.failed
    )?;
    for f in &t.figures {
        writeln!(out, "figure: {}", f.display())?;
    }
    Ok(())
}

/// Where each stage's time went (`--timings`), on stderr: one line a stage and the total.
pub fn timings(t: &Timings) {
    let mut line = String::from("timings:");
    for (stage, d) in t.stages() {
        line.push_str(&format!(" {stage} {:.3} s,", d.as_secs_f64()));
    }
    eprintln!("{line} total {:.3} s", t.total().as_secs_f64());
}

/// Prints one run's diagnosis.
pub fn diagnosis(out: &mut impl Write, d: &RunDiagnosis) -> std::io::Result<()> {
    writeln!(
        out,
        "{} ({} the accumulator, {} cycles): {}",
        d.path,
        if d.accumulator { "with" } else { "without" },
        d.cycles,
        d.worst().label()
    )?;
    for f in &d.findings {
        writeln!(
            out,
            "  {:<7} {:<13} {}",
            f.verdict.label(),
            f.key,
            f.evidence
        )?;
        if !f.rule.is_empty() {
            writeln!(out, "  {:<7} {:<13} rule: {}", "", "", f.rule)?;
        }
        if !f.action.is_empty() {
            writeln!(out, "  {:<7} {:<13} do: {}", "", "", f.action)?;
        }
    }
    Ok(())
}

/// One row of [`model_comparison`].
fn agreement_row(name: &str, a: &Agreement) -> String {
    let t = &a.table2;
    format!(
        "{name:<8} {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>+9.2} {:>+9.3}",
        t.multiple_r,
        t.r_squared,
        t.pearson,
        t.spearman,
        a.nrmse,
        a.peak_error_pct,
        a.peak_time_error_s
    )
}

/// `check`'s table: Table 2, NRMSE and the peak errors per cycle and overall, and the fitted
/// loads.
pub fn model_comparison(
    out: &mut impl Write,
    path: &str,
    c: &ModelComparison,
    loads: &[f64],
) -> std::io::Result<()> {
    writeln!(out, "{path}")?;
    writeln!(
        out,
        "{:<8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9}",
        "cycle", "mult. R", "R^2", "Pearson", "Spearman", "NRMSE", "peak [%]", "t_pk [s]"
    )?;
    for cy in &c.cycles {
        writeln!(
            out,
            "{}",
            agreement_row(&cy.span.cycle.to_string(), &cy.agreement)
        )?;
    }
    writeln!(out, "{}", agreement_row("overall", &c.overall))?;
    let l: Vec<String> = loads.iter().map(|m| format!("{m:.1}")).collect();
    writeln!(out, "cycle loads [kg]: {}", l.join(", "))
}

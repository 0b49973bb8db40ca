//! The report's sections, one function each, in display order: key figures, runs, Table 1,
//! Table 2, per-cycle peaks, energy, flags, figures, definitions, traceability.

use std::fmt::Write as _;

use base64::Engine as _;

use super::escape;
use crate::i18n::labels;
use crate::number::{fixed, scientific, significant};
use crate::units::PressureUnit;
use crate::{CycleEnergy, DescriptiveStats, FlagStatus, Lang, Report, Table1, Table2};

/// The peak ratio and the accumulator's energy share.
pub(super) fn key_figures(h: &mut String, report: &Report) {
    let lang = report.lang;
    let l = &labels(lang).report;
    let _ = writeln!(
        h,
        "<h2 id=\"key-figures\">{}</h2>\n<table id=\"key-figures-table\">",
        l.key_figures
    );
    let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or(l.not_available.to_owned(), f);
    let _ = writeln!(
        h,
        "<tr><th>{}</th><td class=\"num\">{}</td></tr>",
        l.peak_ratio,
        opt(report.peak_ratio, &|v| significant(lang, v, 3))
    );
    let _ = writeln!(
        h,
        "<tr><th>{}</th><td class=\"num\">{}</td></tr>\n</table>",
        l.energy_share,
        opt(report.accumulator_energy_share, &|v| format!(
            "{} %",
            fixed(lang, 100.0 * v, 1)
        ))
    );
}

/// One metadata table per run, everything escaped.
pub(super) fn runs(h: &mut String, report: &Report) {
    let lang = report.lang;
    let l = &labels(lang).report;
    let _ = writeln!(h, "<h2 id=\"runs\">{}</h2>", l.runs);
    for (i, run) in report.runs.iter().enumerate() {
        let _ = writeln!(
            h,
            "<table class=\"run-meta\" id=\"run-{i}\">\n<caption>{} {}</caption>\n\
             <tr><th>{}</th><td>{}</td></tr>\n<tr><th>{}</th><td class=\"num\">{}</td></tr>",
            l.run,
            escape(&run.name),
            l.series,
            escape(&series_name(lang, &run.series)),
            l.cycles,
            run.cycles
        );
        if run.metadata.is_empty() {
            let _ = writeln!(h, "<tr><td colspan=\"2\">{}</td></tr>", l.no_metadata);
        }
        for (k, v) in &run.metadata {
            let _ = writeln!(h, "<tr><th>{}</th><td>{}</td></tr>", escape(k), escape(v));
        }
        h.push_str("</table>\n");
    }
}

/// The paper's Table 1, with as many significant digits as the paper prints.
pub(super) fn table1(h: &mut String, t1: &Table1, lang: Lang, unit: PressureUnit) {
    let all = labels(lang);
    let l = &all.report;
    let _ = writeln!(
        h,
        "<h2 id=\"table1\">{}</h2>\n<table id=\"table1-table\">\n<caption>{}</caption>\n\
         <tr><th></th><th>{}</th><th>{}</th></tr>\n<tr><th>{}</th><th colspan=\"2\">{}</th></tr>",
        l.table1,
        unit.relabel(l.table1_caption, lang),
        l.without,
        l.with,
        all.name,
        all.value
    );
    // in the unit (a variance in its square, kurtosis and skewness as they are)
    let u = |v: f64, power| unit.scale(v, power);
    let na = |v: Option<f64>, power, digits| {
        v.map_or(l.excel_na.to_owned(), |v| {
            significant(lang, u(v, power), digits)
        })
    };
    let rows = |s: &DescriptiveStats| -> [String; 14] {
        [
            significant(lang, u(s.mean, 1), 5),
            na(s.standard_error, 1, 4),
            significant(lang, u(s.median, 1), 5),
            na(s.mode, 1, 5),
            na(s.standard_deviation, 1, 5),
            na(s.sample_variance, 2, 5),
            na(s.kurtosis, 0, 4),
            na(s.skewness, 0, 4),
            significant(lang, u(s.range, 1), 5),
            significant(lang, u(s.minimum, 1), 5),
            significant(lang, u(s.maximum, 1), 5),
            significant(lang, u(s.sum, 1), 6),
            s.count.to_string(),
            na(s.confidence_level_95, 1, 4),
        ]
    };
    let (a, b) = (rows(&t1.without), rows(&t1.with));
    for (i, name) in all.stats.table1_rows.iter().enumerate() {
        let _ = writeln!(
            h,
            "<tr><th>{name}</th><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>",
            a[i], b[i]
        );
    }
    h.push_str("</table>\n");
}

/// The condition of the stand: each run's diagnosed quantities with verdict, evidence,
/// rule and action (the evidence, rule and action as diagnose words them).
pub(super) fn condition(h: &mut String, report: &Report) {
    if report.condition.is_empty() {
        return;
    }
    let l = &labels(report.lang).report;
    let _ = writeln!(
        h,
        "<h2 id=\"condition\">{}</h2>\n<table id=\"condition-table\">\n<caption>{}</caption>\n<tr>{}</tr>",
        l.condition_heading,
        escape(l.condition_caption),
        l.condition_columns
            .iter()
            .map(|c| format!("<th>{c}</th>"))
            .collect::<String>()
    );
    for r in &report.condition {
        let class = match r.verdict.as_str() {
            "OK" => "ok",
            "WARN" | "UNKNOWN" => "warning",
            "ALARM" => "alarm",
            _ => "",
        };
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td class=\"{class}\">{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&r.run),
            l.condition_series[usize::from(r.accumulator)],
            escape(&r.quantity),
            escape(&r.verdict),
            escape(&r.evidence),
            escape(&r.rule),
            escape(&r.action)
        );
    }
    h.push_str("</table>\n");
}

/// Where model and experiment differ: the residuals by phase, and the phase with the largest
/// share with what the paper's model lacks there.
pub(super) fn residuals(
    h: &mut String,
    rows: &[crate::ResidualRow],
    lang: Lang,
    unit: PressureUnit,
) {
    if rows.is_empty() {
        return;
    }
    let l = &labels(lang).report;
    let _ = writeln!(
        h,
        "<h3 id=\"residuals\">{}</h3>\n<table id=\"residuals-table\">\n<caption>{}</caption>\n<tr>{}</tr>",
        l.residuals_heading,
        l.residuals_caption,
        l.residuals_columns
            .iter()
            .map(|c| format!("<th>{}</th>", unit.relabel(c, lang)))
            .collect::<String>()
    );
    for r in rows {
        let _ = writeln!(
            h,
            "<tr><th>{}</th><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{} %</td></tr>",
            l.phases[r.phase.index()],
            r.samples,
            fixed(lang, unit.from_mpa(r.rms_mpa), 3),
            fixed(lang, unit.from_mpa(r.mean_mpa), 3),
            fixed(lang, 100.0 * r.share, 1)
        );
    }
    h.push_str("</table>\n");
    if let Some(top) = rows
        .iter()
        .filter(|r| r.share.is_finite())
        .max_by(|a, b| a.share.total_cmp(&b.share))
    {
        let _ = writeln!(
            h,
            "<p id=\"residuals-cause\">{} {} ({} %): {}.</p>",
            l.residuals_largest,
            l.phases[top.phase.index()],
            fixed(lang, 100.0 * top.share, 1),
            l.phase_causes[top.phase.index()]
        );
    }
}

/// The paper's Table 2 (model vs experiment).
pub(super) fn table2(h: &mut String, t2: &Table2, lang: Lang) {
    let all = labels(lang);
    let l = &all.report;
    let _ = writeln!(
        h,
        "<h2 id=\"table2\">{}</h2>\n<table id=\"table2-table\">\n<caption>{}</caption>\n\
         <tr><th>{}</th><th>{}</th></tr>",
        l.table2, l.table2_caption, all.name, all.value
    );
    for (name, v) in
        l.table2_rows
            .iter()
            .zip([t2.multiple_r, t2.r_squared, t2.spearman, t2.pearson])
    {
        let _ = writeln!(
            h,
            "<tr><th>{name}</th><td class=\"num\">{}</td></tr>",
            significant(lang, v, 4)
        );
    }
    let _ = writeln!(
        h,
        "<tr><th>{}</th><td class=\"num\">{}</td></tr>",
        all.stats.observations, t2.observations
    );
    if let Some(f) = t2.f {
        let _ = writeln!(
            h,
            "<tr><th>{}</th><td class=\"num\">{}</td></tr>",
            l.f_stat,
            significant(lang, f, 4)
        );
    }
    if let Some(p) = t2.significance_f {
        let _ = writeln!(
            h,
            "<tr><th>{}</th><td class=\"num\">{}</td></tr>",
            all.stats.significance_f,
            scientific(lang, p)
        );
    }
    h.push_str("</table>\n");
}

/// Per-cycle peaks: one row per cycle number, one column per run.
pub(super) fn peaks(h: &mut String, report: &Report) {
    let lang = report.lang;
    let all = labels(lang);
    let l = &all.report;
    let mut runs: Vec<(&str, &str)> = Vec::new();
    for c in &report.cycles {
        if !runs.contains(&(c.run.as_str(), c.series.as_str())) {
            runs.push((c.run.as_str(), c.series.as_str()));
        }
    }
    let mut numbers: Vec<u32> = report.cycles.iter().map(|c| c.cycle).collect();
    numbers.sort_unstable();
    numbers.dedup();
    let _ = write!(
        h,
        "<h2 id=\"peaks\">{}</h2>\n<table id=\"peaks-table\">\n<tr><th>{}</th>",
        l.peaks_heading, all.cycle
    );
    for (run, series) in &runs {
        let _ = write!(
            h,
            "<th>{}<br>{}, {}</th>",
            escape(run),
            escape(&series_name(lang, series)),
            report.units.relabel(l.peak_mpa, lang)
        );
    }
    h.push_str("</tr>\n");
    for n in numbers {
        let _ = write!(h, "<tr><th>{n}</th>");
        for (run, series) in &runs {
            let cell = report
                .cycles
                .iter()
                .find(|c| c.cycle == n && c.run == *run && c.series == *series)
                .map_or(String::new(), |c| {
                    fixed(lang, report.units.from_mpa(c.peak_mpa), 3)
                });
            let _ = write!(h, "<td class=\"num\">{cell}</td>");
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
}

/// Energies per cycle \[kJ\] and their total.
pub(super) fn energy(h: &mut String, report: &Report) {
    let lang = report.lang;
    let all = labels(lang);
    let l = &all.report;
    let _ = writeln!(
        h,
        "<h2 id=\"energy\">{}</h2>\n<table id=\"energy-table\">\n\
         <tr><th>{}</th><th>{}</th><th>{}</th><th>{}</th><th>{}</th><th>{}</th></tr>",
        l.energy_heading,
        all.cycle,
        l.lift_kj,
        l.stored_kj,
        l.returned_kj,
        l.delivered_kj,
        l.delivered_share
    );
    let row = |label: String, e: &CycleEnergy| {
        let share = if e.lift_j != 0.0 {
            format!("{} %", fixed(lang, 100.0 * e.delivered_j / e.lift_j, 1))
        } else {
            "—".to_owned()
        };
        let kj = |j: f64| format!("<td class=\"num\">{}</td>", fixed(lang, j / 1e3, 3));
        format!(
            "<tr><th>{label}</th>{}{}{}{}<td class=\"num\">{share}</td></tr>\n",
            kj(e.lift_j),
            kj(e.stored_j),
            kj(e.returned_j),
            kj(e.delivered_j)
        )
    };
    for e in &report.energy {
        h.push_str(&row(e.cycle.to_string(), e));
    }
    let sum = |f: fn(&CycleEnergy) -> f64| report.energy.iter().map(f).sum::<f64>();
    let total = CycleEnergy {
        cycle: 0,
        lift_j: sum(|e| e.lift_j),
        stored_j: sum(|e| e.stored_j),
        returned_j: sum(|e| e.returned_j),
        delivered_j: sum(|e| e.delivered_j),
    };
    h.push_str(&row(all.stats.total.to_owned(), &total));
    h.push_str("</table>\n");
}

/// The diagnostic flags as the caller passed them.
pub(super) fn flags(h: &mut String, report: &Report) {
    let all = labels(report.lang);
    let l = &all.report;
    let _ = writeln!(h, "<h2 id=\"flags\">{}</h2>", l.flags);
    if report.flags.is_empty() {
        let _ = writeln!(h, "<p>{}</p>", l.no_flags);
        return;
    }
    let _ = writeln!(
        h,
        "<table id=\"flags-table\">\n<tr><th>{}</th><th>{}</th><th>{}</th><th>{}</th><th>{}</th></tr>",
        l.status, l.quantity, all.value, l.limit, l.meaning
    );
    for f in &report.flags {
        let (class, label) = match f.status {
            FlagStatus::Ok => ("ok", l.statuses[0]),
            FlagStatus::Warning => ("warning", l.statuses[1]),
            FlagStatus::Alarm => ("alarm", l.statuses[2]),
        };
        let _ = writeln!(
            h,
            "<tr><td class=\"{class}\">{label}</td><td>{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td><td>{}</td></tr>",
            escape(&f.quantity),
            escape(&f.value),
            escape(&f.limit),
            escape(&f.message)
        );
    }
    h.push_str("</table>\n");
}

/// The figures, embedded as data URIs, numbered.
pub(super) fn figures(h: &mut String, report: &Report) {
    let l = &labels(report.lang).report;
    let _ = writeln!(h, "<h2 id=\"figures\">{}</h2>", l.figures);
    let b64 = base64::engine::general_purpose::STANDARD;
    for (i, f) in report.figures.iter().enumerate() {
        let cap = escape(&f.caption);
        let _ = writeln!(
            h,
            "<figure id=\"figure-{}\"><img src=\"data:image/png;base64,{}\" alt=\"{cap}\">\
             <figcaption>{} {}. {cap}</figcaption></figure>",
            i + 1,
            b64.encode(&f.png),
            l.figure,
            i + 1
        );
    }
}

/// The terms, with the seal-wear limit the analysis applied.
pub(super) fn definitions(h: &mut String, report: &Report) {
    let lang = report.lang;
    let l = &labels(lang).report;
    let _ = writeln!(h, "<h2 id=\"definitions\">{}</h2>\n<dl>", l.definitions);
    for (term, def) in l.definitions_list {
        let _ = writeln!(h, "<dt>{term}</dt><dd>{def}</dd>");
    }
    let decrement = match report.seal_wear_limit {
        Some(limit) => {
            let (before, after) = l.decrement_limit;
            format!(
                "{}; {before}{}{after}.",
                l.decrement_definition,
                fixed(lang, limit, 3)
            )
        }
        None => format!("{}.", l.decrement_definition),
    };
    let _ = writeln!(h, "<dt>{}</dt><dd>{decrement}</dd>", l.decrement_term);
    h.push_str("</dl>\n");
}

/// The software and every input with its SHA-256.
pub(super) fn traceability(h: &mut String, report: &Report) {
    let l = &labels(report.lang).report;
    let _ = writeln!(h, "<h2 id=\"traceability\">{}</h2>", l.traceability);
    if let Some(sw) = &report.software {
        let _ = writeln!(
            h,
            "<table id=\"software-table\">\n<caption>{}</caption>\n<tr><th>{}</th><td>{} {}</td></tr>",
            l.software,
            l.software,
            escape(&sw.name),
            escape(&sw.version)
        );
        let _ = writeln!(
            h,
            "<tr><th>hydrobench-reports</th><td>{}</td></tr>",
            env!("CARGO_PKG_VERSION")
        );
        for (k, v) in &sw.details {
            let _ = writeln!(h, "<tr><th>{}</th><td>{}</td></tr>", escape(k), escape(v));
        }
        h.push_str("</table>\n");
    }
    let _ = writeln!(
        h,
        "<table id=\"inputs-table\">\n<caption>{}</caption>\n<tr><th>{}</th><th>{}</th><th>SHA-256</th></tr>",
        l.inputs, l.path, l.size
    );
    for f in &report.inputs {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td class=\"num\">{}</td><td><code>{}</code></td></tr>",
            escape(&f.path),
            f.bytes,
            escape(&f.sha256)
        );
    }
    h.push_str("</table>\n");
}

/// The report's name of the series `key` ("without" / "with"), else the key itself.
fn series_name(lang: Lang, key: &str) -> String {
    let l = &labels(lang).report;
    match key {
        "without" => l.without.to_owned(),
        "with" => l.with.to_owned(),
        other => other.to_owned(),
    }
}

/// The Design section: the chosen parameters against the baseline, the predicted figures
/// with their 95 % intervals, the constraints (kept, active) and the Pareto figure.
pub(super) fn design(h: &mut String, d: &crate::design::DesignSection, lang: Lang) {
    let l = &labels(lang).design;
    let num = |v: f64| fixed(lang, v, 4);
    let sci = |v: f64| escape(&format!("{v:.4e}"));
    let row = |cells: &[String]| {
        cells
            .iter()
            .map(|c| format!("<td>{c}</td>"))
            .collect::<String>()
    };
    let heads = |cols: &[&str]| {
        cols.iter()
            .map(|c| format!("<th>{c}</th>"))
            .collect::<String>()
    };
    let _ = writeln!(
        h,
        "<h2 id=\"design\">{}</h2>\n<p>{}</p>",
        l.heading,
        escape(l.caption)
    );
    if !d.feasible {
        let _ = writeln!(h, "<p class=\"alarm\">{}</p>", l.infeasible);
    }
    let _ = writeln!(
        h,
        "<table id=\"design-parameters\">\n<tr>{}</tr>",
        heads(&l.parameter_columns)
    );
    for p in &d.parameters {
        let _ = writeln!(
            h,
            "<tr>{}</tr>",
            row(&[
                escape(&p.key),
                escape(&p.unit),
                sci(p.baseline),
                sci(p.chosen),
                sci(p.min),
                sci(p.max)
            ])
        );
    }
    h.push_str("</table>\n");
    let _ = writeln!(
        h,
        "<table id=\"design-figures\">\n<tr>{}</tr>",
        heads(&l.figure_columns)
    );
    for (name, (b, c, lo, hi)) in [(l.mean_peak, d.peak_mpa), (l.energy_share, d.energy_share)] {
        let _ = writeln!(
            h,
            "<tr>{}</tr>",
            row(&[
                name.to_owned(),
                num(b),
                num(c),
                format!("[{}; {}]", num(lo), num(hi))
            ])
        );
    }
    h.push_str("</table>\n");
    let _ = writeln!(
        h,
        "<table id=\"design-constraints\">\n<tr>{}</tr>",
        heads(&l.constraint_columns)
    );
    for c in &d.constraints {
        let (class, status) = if c.satisfied {
            ("ok", l.kept)
        } else {
            ("alarm", l.broken)
        };
        let status = if c.active {
            format!("{status}, {}", l.active)
        } else {
            status.to_owned()
        };
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td class=\"num\">{}</td><td class=\"{class}\">{status}</td><td>{}</td></tr>",
            escape(&c.name),
            num(c.value),
            escape(&c.source)
        );
    }
    h.push_str("</table>\n");
    if let Some(png) = &d.pareto_png {
        let b64 = base64::engine::general_purpose::STANDARD;
        let cap = escape(l.pareto_caption);
        let _ = writeln!(
            h,
            "<figure id=\"design-pareto\"><img src=\"data:image/png;base64,{}\" alt=\"{cap}\">\
             <figcaption>{cap} ({})</figcaption></figure>",
            b64.encode(png),
            d.front
        );
    }
}

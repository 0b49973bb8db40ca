//! The tables `table1`, `table2`, `analyse`, `report` and `demo` print: the paper's Table 1
//! and Table 2 as Excel's Data Analysis tool pack prints them (English, or Russian with the
//! paper's names and a decimal comma) and the with/without comparison, in aligned columns.
//!
//! Names come from the one label table (`hydrobench_reports::i18n`), numbers from the one
//! formatter (`hydrobench_reports::number::precise`: 7 significant digits, `n/a` for an
//! undefined statistic, never NaN).

use std::io::{self, Write};

use hydrobench_analyse::stats::{Comparison, Descriptive, Regression};
use hydrobench_reports::number::precise;
use hydrobench_reports::units::PressureUnit;
use hydrobench_reports::{Lang, labels};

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

//! The analysis as an Excel workbook: `hydrobench analyse --xlsx FILE` and
//! `hydrobench report --xlsx FILE`.
//!
//! Sheets, in this order (names and every label from `hydrobench_reports::i18n`, in the
//! language asked for):
//! - **Table 1**: Excel's Descriptive Statistics of the per-cycle peak pressure, as the
//!   Data Analysis tool pack and the paper lay it out (the 14 rows in Excel's order, one
//!   column per series: without, then with the accumulator), a unit column beside it, and
//!   below it the comparison of the two series when the analysis made one.
//! - **Table 2** (when a model comparison was made: the report): Excel's Regression output
//!   of the model's pressure (y) on the measured one (x): Regression Statistics, ANOVA,
//!   the coefficients with t Stat, P-value, Lower and Upper 95%, then the Pearson and
//!   Spearman correlations with their p-values.
//! - **Cycles**: one row per cycle, every quantity of [`Cycle`]; **Energy**: the series'
//!   mean energies and share; **Runs** and **Run metadata**.
//! - **Diagnosis** (when the report diagnosed the runs): `hydrobench diagnose`'s rows.
//!
//! Numbers are written as numbers with a number format, never as text; units are in the
//! column heads (pressures in MPa, energies in kJ, times in s, as in `--json`, whatever
//! `--units` says). A statistic that is undefined for the data is Excel's own error value,
//! as the tool pack shows it ([`Undefined`]); a per-cycle quantity that does not exist (no
//! accumulator column, no oscillation) is an empty cell. Never NaN.
//!
//! ```no_run
//! use hydrobench_analyse::analysis::{Options, analyse_runs};
//! use hydrobench_analyse::xlsx::Workbook;
//! use hydrobench_reports::Lang;
//!
//! let a = analyse_runs(&["runs/".into()], &Options::new(vec!["accumulator".into()])?)?;
//! Workbook::of_analysis(&a, Lang::Ru).write("analysis.xlsx".as_ref(), false)?;
//! # Ok::<(), hydrobench_analyse::Error>(())
//! ```

use std::io::Write as _;
use std::path::Path;

use hydrobench_model::bench::Accumulator;
use hydrobench_reports::i18n::Labels;
use hydrobench_reports::{ConditionRow, Lang, labels};
use rust_xlsxwriter::{ColNum, Format, Formula, RowNum, Workbook as Xlsx, Worksheet, XlsxError};

use crate::analysis::{Analysis, SeriesResult};
use crate::cycles::Cycle;
use crate::report::Built;
use crate::stats::{Descriptive, Regression};
use crate::{Error, Result};

/// How Excel shows a statistic it cannot compute: the error value in its cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Undefined {
    /// `#N/A`: no value (Excel MODE when no value repeats).
    Na,
    /// `#DIV/0!`: a division by zero (a standard deviation of one value, the skewness and
    /// kurtosis of a constant series, a t statistic over a zero standard error).
    Div0,
    /// `#NUM!`: no number (the F of a perfect fit and its significance).
    Num,
}

impl Undefined {
    /// Excel's text of the error value.
    pub fn text(self) -> &'static str {
        match self {
            Undefined::Na => "#N/A",
            Undefined::Div0 => "#DIV/0!",
            Undefined::Num => "#NUM!",
        }
    }
}

/// What one workbook shows: the analysis, and what the report adds to it.
#[derive(Debug, Clone, Copy)]
pub struct Workbook<'a> {
    /// Table 1, the cycles, the energies, the runs.
    pub analysis: &'a Analysis,
    /// Table 2: model vs experiment (the report's), when compared.
    pub table2: Option<&'a Regression>,
    /// The condition of the stand (the report's diagnosis), empty when not diagnosed.
    pub diagnosis: &'a [ConditionRow],
    /// The language of every label.
    pub lang: Lang,
}

impl<'a> Workbook<'a> {
    /// The workbook of `hydrobench analyse`: no model comparison, no diagnosis.
    pub fn of_analysis(analysis: &'a Analysis, lang: Lang) -> Workbook<'a> {
        Workbook {
            analysis,
            table2: None,
            diagnosis: &[],
            lang,
        }
    }

    /// The workbook of a report: its analysis, its Table 2 and its diagnosis, in its
    /// language.
    pub fn of_report(built: &'a Built) -> Workbook<'a> {
        Workbook {
            analysis: &built.analysis,
            table2: built.report.table2.as_ref(),
            diagnosis: &built.report.condition,
            lang: built.report.lang,
        }
    }

    /// The `.xlsx` file's bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        self.build()
            .map_err(|e| Error::Workbook(format!("making the workbook: {e}")))
    }

    /// Writes the workbook to `path` (see [`check_target`]); an existing file only with
    /// `force`. The workbook is made in memory first, so a failure to make it leaves no
    /// file; a file that could not be written completely is removed, never left half.
    pub fn write(&self, path: &Path, force: bool) -> Result<()> {
        check_target(path, force)?;
        let bytes = self.to_bytes()?;
        let mut file =
            hydrobench_store::sink::output::create(path, force).map_err(|e| match e {
                hydrobench_can::Error::Exists { .. } => exists(path),
                other => Error::Acquire(other),
            })?;
        file.write_all(&bytes)
            .and_then(|()| file.sync_all())
            .map_err(|source| {
                // Only a regular file: a device or a pipe written into holds no file.
                if std::fs::symlink_metadata(path).is_ok_and(|m| m.is_file()) {
                    let _ = std::fs::remove_file(path);
                }
                Error::File {
                    action: "writing",
                    path: path.to_owned(),
                    source,
                }
            })
    }

    fn build(&self) -> std::result::Result<Vec<u8>, XlsxError> {
        let l = labels(self.lang);
        let f = Formats::new();
        let mut wb = Xlsx::new();
        let [t1, t2, cycles, energy, runs, metadata, diagnosis] = l.workbook.sheets;
        table1(sheet(&mut wb, t1)?, self.analysis, l, &f)?;
        if let Some(r) = self.table2 {
            table2(sheet(&mut wb, t2)?, r, l, &f)?;
        }
        cycle_table(sheet(&mut wb, cycles)?, self.analysis, l, &f)?;
        energy_table(sheet(&mut wb, energy)?, self.analysis, l, &f)?;
        run_table(sheet(&mut wb, runs)?, self.analysis, l, &f)?;
        metadata_table(sheet(&mut wb, metadata)?, self.analysis, l, &f)?;
        if !self.diagnosis.is_empty() {
            diagnosis_table(sheet(&mut wb, diagnosis)?, self.diagnosis, l, &f)?;
        }
        for ws in wb.worksheets_mut() {
            ws.set_autofit_max_width(480);
            ws.autofit();
        }
        wb.save_to_buffer()
    }
}

/// Refuses, before any work is done, a workbook `path` that does not end in `.xlsx`
/// (Excel opens a workbook by its extension), one in a folder that does not exist, and
/// an existing file without `force` (`hydrobench_store::sink::output`'s rule: no command
/// overwrites a user's file unless told to).
pub fn check_target(path: &Path, force: bool) -> Result<()> {
    let xlsx = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xlsx"));
    if !xlsx {
        return Err(Error::Workbook(format!(
            "{}: an Excel workbook's name must end in .xlsx",
            path.display()
        )));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        return Err(Error::Workbook(format!(
            "{}: {} is not a folder (it does not exist, or it is a file)",
            path.display(),
            dir.display()
        )));
    }
    hydrobench_store::sink::output::refuse_existing(path, force).map_err(|_| exists(path))
}

fn exists(path: &Path) -> Error {
    Error::Workbook(format!(
        "{} exists: refusing to overwrite it (--force overwrites it)",
        path.display()
    ))
}

fn sheet<'w>(wb: &'w mut Xlsx, name: &str) -> std::result::Result<&'w mut Worksheet, XlsxError> {
    let ws = wb.add_worksheet();
    ws.set_name(name)?;
    Ok(ws)
}

/// The number formats: what a cell shows, never what it holds (every number keeps its
/// full precision).
struct Formats {
    head: Format,
    title: Format,
    /// Table 1, Table 2: Excel's tool pack shows General; four decimals as the paper.
    stat: Format,
    int: Format,
    /// p-values, significance levels and the diagnosis' SI values (scientific).
    p: Format,
    /// MPa, s, kJ, rad.
    fixed: Format,
    share: Format,
}

impl Formats {
    fn new() -> Formats {
        Formats {
            head: Format::new().set_bold().set_text_wrap(),
            title: Format::new().set_bold(),
            stat: Format::new().set_num_format("0.0000"),
            int: Format::new().set_num_format("0"),
            p: Format::new().set_num_format("0.000E+00"),
            fixed: Format::new().set_num_format("0.000"),
            share: Format::new().set_num_format("0.0%"),
        }
    }
}

type Written = std::result::Result<(), XlsxError>;

/// A number, or an empty cell when it is not finite (a missing value in the data).
fn num(ws: &mut Worksheet, row: RowNum, col: ColNum, v: Option<f64>, f: &Format) -> Written {
    if let Some(v) = v.filter(|v| v.is_finite()) {
        ws.write_number_with_format(row, col, v, f)?;
    }
    Ok(())
}

/// A statistic, or Excel's error value `undefined` in its place.
fn stat(
    ws: &mut Worksheet,
    row: RowNum,
    col: ColNum,
    v: Option<f64>,
    undefined: Undefined,
    f: &Format,
) -> Written {
    match v.filter(|v| v.is_finite()) {
        Some(v) => ws.write_number_with_format(row, col, v, f).map(|_| ()),
        None => {
            let e = undefined.text();
            ws.write_formula(row, col, Formula::new(e).set_result(e))
                .map(|_| ())
        }
    }
}

fn heads(ws: &mut Worksheet, row: RowNum, col: ColNum, heads: &[&str], f: &Format) -> Written {
    for (i, h) in heads.iter().enumerate() {
        ws.write_string_with_format(row, col + i as ColNum, *h, f)?;
    }
    Ok(())
}

/// The head of a series' column: "Without accumulator" / "With accumulator" for a series
/// of the accumulator alone, else its name (`operator=anna,accumulator=on`, `all`).
fn series_head(s: &SeriesResult, l: &Labels) -> String {
    match s.name.accumulator() {
        Some(Accumulator::Off) if !s.name.to_string().contains(',') => l.report.without.into(),
        Some(Accumulator::On) if !s.name.to_string().contains(',') => l.report.with.into(),
        _ => s.name.to_string(),
    }
}

/// Table 1's rows of one series, in Excel's order (`table1_rows`), with the error value
/// Excel shows when a row is undefined, and the power of MPa each row carries.
fn table1_rows(d: &Descriptive) -> [(Option<f64>, Undefined, i32); 14] {
    use Undefined::{Div0, Na};
    [
        (Some(d.mean), Div0, 1),
        (d.standard_error, Div0, 1),
        (Some(d.median), Na, 1),
        (d.mode, Na, 1),
        (d.standard_deviation, Div0, 1),
        (d.sample_variance, Div0, 2),
        (d.kurtosis, Div0, 0),
        (d.skewness, Div0, 0),
        (Some(d.range), Na, 1),
        (Some(d.minimum), Na, 1),
        (Some(d.maximum), Na, 1),
        (Some(d.sum), Na, 1),
        (Some(d.count as f64), Na, 0),
        (d.confidence_level_95, Div0, 1),
    ]
}

fn table1(ws: &mut Worksheet, a: &Analysis, l: &Labels, f: &Formats) -> Written {
    ws.write_string_with_format(0, 0, l.analysis.table1_heading, &f.title)?;
    let series: Vec<(&SeriesResult, &Descriptive)> = a
        .series
        .iter()
        .filter_map(|s| s.table1.as_ref().map(|d| (s, d)))
        .collect();
    let unit_col = series.len() as ColNum + 1;
    for (i, (s, _)) in series.iter().enumerate() {
        ws.write_string_with_format(2, i as ColNum + 1, series_head(s, l), &f.head)?;
    }
    ws.write_string_with_format(2, unit_col, l.workbook.unit, &f.head)?;
    let squared = format!("{}²", l.mpa);
    for (r, name) in l.stats.table1_rows.iter().enumerate() {
        let row = 3 + r as RowNum;
        ws.write_string(row, 0, *name)?;
        for (i, (_, d)) in series.iter().enumerate() {
            let (v, undefined, _) = table1_rows(d)[r];
            let fmt = if r == 12 { &f.int } else { &f.stat };
            stat(ws, row, i as ColNum + 1, v, undefined, fmt)?;
        }
        let power = series.first().map_or(0, |(_, d)| table1_rows(d)[r].2);
        let unit = match power {
            1 => l.mpa,
            2 => squared.as_str(),
            _ => "",
        };
        ws.write_string(row, unit_col, unit)?;
    }
    let Some(c) = &a.comparison else {
        return Ok(());
    };
    let p = &c.peaks;
    let cl = &l.comparison;
    let top = 3 + 14 + 1;
    ws.write_string_with_format(top, 0, l.analysis.peaks_compared, &f.title)?;
    let rows: [(&str, Option<f64>, Undefined, &Format, &str); 9] = [
        (
            cl.ratio_of_means,
            Some(p.ratio_of_means),
            Undefined::Div0,
            &f.stat,
            "",
        ),
        (
            cl.ratio_interval,
            p.ratio_lower_95,
            Undefined::Num,
            &f.stat,
            "",
        ),
        (
            cl.ratio_interval,
            p.ratio_upper_95,
            Undefined::Num,
            &f.stat,
            "",
        ),
        (cl.welch_t, Some(p.welch_t), Undefined::Div0, &f.stat, ""),
        (cl.welch_df, Some(p.welch_df), Undefined::Div0, &f.stat, ""),
        (cl.welch_p, Some(p.welch_p), Undefined::Div0, &f.p, ""),
        (cl.anova_f, Some(p.anova_f), Undefined::Div0, &f.stat, ""),
        (cl.anova_p, Some(p.anova_p), Undefined::Div0, &f.p, ""),
        (
            l.workbook.pump_energy_saved_pct,
            c.pump_energy_saved_pct,
            Undefined::Div0,
            &f.stat,
            "%",
        ),
    ];
    for (i, (name, v, undefined, fmt, unit)) in rows.into_iter().enumerate() {
        let row = top + 1 + i as RowNum;
        // The interval's two bounds: one label, "lower" and "upper" as Excel's heads say.
        let label = match i {
            1 => format!("{name}: {}", l.stats.lower_95),
            2 => format!("{name}: {}", l.stats.upper_95),
            _ => name.to_owned(),
        };
        ws.write_string(row, 0, label)?;
        stat(ws, row, 1, v, undefined, fmt)?;
        ws.write_string(row, unit_col, unit)?;
    }
    Ok(())
}

fn table2(ws: &mut Worksheet, r: &Regression, l: &Labels, f: &Formats) -> Written {
    let s = &l.stats;
    let w = &l.workbook;
    ws.write_string_with_format(0, 0, w.table2_title, &f.title)?;
    ws.write_string(2, 0, w.summary_output)?;
    ws.write_string_with_format(4, 0, w.regression_statistics, &f.title)?;
    let n = |v: f64| Some(v);
    let block: [(&str, Option<f64>, &Format); 5] = [
        (s.multiple_r, n(r.multiple_r), &f.stat),
        (s.r_square, n(r.r_squared), &f.stat),
        (s.adjusted_r_square, n(r.adjusted_r_squared), &f.stat),
        (s.standard_error, n(r.standard_error), &f.stat),
        (s.observations, n(r.observations as f64), &f.int),
    ];
    for (i, (name, v, fmt)) in block.into_iter().enumerate() {
        let row = 5 + i as RowNum;
        ws.write_string(row, 0, name)?;
        num(ws, row, 1, v, fmt)?;
    }
    // ANOVA: Excel's rows, MS = SS / df.
    ws.write_string_with_format(11, 0, s.anova, &f.title)?;
    let [df, ss, ms, fh] = s.anova_heads;
    heads(ws, 12, 1, &[df, ss, ms, fh, s.significance_f], &f.head)?;
    let df_res = r.df_residual as f64;
    ws.write_string(13, 0, s.regression)?;
    num(ws, 13, 1, n(1.0), &f.int)?;
    num(ws, 13, 2, n(r.ss_regression), &f.stat)?;
    num(ws, 13, 3, n(r.ss_regression), &f.stat)?;
    stat(ws, 13, 4, r.f, Undefined::Num, &f.stat)?;
    stat(ws, 13, 5, r.significance_f, Undefined::Num, &f.p)?;
    ws.write_string(14, 0, s.residual)?;
    num(ws, 14, 1, n(df_res), &f.int)?;
    num(ws, 14, 2, n(r.ss_residual), &f.stat)?;
    num(ws, 14, 3, n(r.ss_residual / df_res), &f.stat)?;
    ws.write_string(15, 0, s.total)?;
    num(ws, 15, 1, n(df_res + 1.0), &f.int)?;
    num(ws, 15, 2, n(r.ss_total), &f.stat)?;
    // Coefficients.
    heads(
        ws,
        17,
        1,
        &[
            s.coefficients,
            s.standard_error,
            s.t_stat,
            s.p_value,
            s.lower_95,
            s.upper_95,
        ],
        &f.head,
    )?;
    let coefficients = [
        (
            s.intercept,
            r.intercept,
            r.intercept_standard_error,
            r.intercept_t,
            r.intercept_p,
            r.intercept_lower_95,
            r.intercept_upper_95,
        ),
        (
            w.x_variable,
            r.slope,
            r.slope_standard_error,
            r.slope_t,
            r.slope_p,
            r.slope_lower_95,
            r.slope_upper_95,
        ),
    ];
    for (i, (name, coef, se, t, p, lo, hi)) in coefficients.into_iter().enumerate() {
        let row = 18 + i as RowNum;
        ws.write_string(row, 0, name)?;
        num(ws, row, 1, n(coef), &f.stat)?;
        num(ws, row, 2, n(se), &f.stat)?;
        stat(ws, row, 3, t, Undefined::Div0, &f.stat)?;
        stat(ws, row, 4, p, Undefined::Div0, &f.p)?;
        num(ws, row, 5, n(lo), &f.stat)?;
        num(ws, row, 6, n(hi), &f.stat)?;
    }
    // The correlations the project computes beside Excel's output.
    ws.write_string_with_format(21, 0, w.correlation, &f.title)?;
    let corr: [(&str, Option<f64>, &Format); 4] = [
        (s.pearson, n(r.pearson), &f.stat),
        (s.pearson_p, r.pearson_p, &f.p),
        (s.spearman, n(r.spearman), &f.stat),
        (s.spearman_p, r.spearman_p, &f.p),
    ];
    for (i, (name, v, fmt)) in corr.into_iter().enumerate() {
        let row = 22 + i as RowNum;
        ws.write_string(row, 0, name)?;
        stat(ws, row, 1, v, Undefined::Div0, fmt)?;
    }
    Ok(())
}

/// The numbers of one cycle after its run, series and number, in `cycle_columns`' order
/// (seal wear, a yes/no, is written apart).
fn cycle_numbers(c: &Cycle) -> [Option<f64>; 19] {
    [
        Some(c.t_lift_start_s),
        Some(c.t_lift_end_s),
        Some(c.lift_duration_s),
        Some(c.angle_range_rad),
        Some(c.peak_piston_mpa),
        Some(c.t_peak_s),
        Some(c.steady_lift_mpa),
        Some(c.overshoot_mpa),
        Some(c.overshoot_pct),
        c.rise_time_s,
        c.peak_accumulator_mpa,
        c.log_decrement,
        c.ringing_period_s,
        // seal_wear's column
        None,
        Some(c.pump_energy_kj),
        Some(c.cylinder_energy_kj),
        c.accumulator_stored_kj,
        c.accumulator_returned_kj,
        c.accumulator_delivered_kj,
    ]
}

fn cycle_table(ws: &mut Worksheet, a: &Analysis, l: &Labels, f: &Formats) -> Written {
    let w = &l.workbook;
    heads(ws, 0, 0, &w.cycle_columns, &f.head)?;
    ws.set_freeze_panes(1, 0)?;
    let seal_col: ColNum = 16;
    let mut row: RowNum = 1;
    for run in &a.runs {
        for c in &run.cycles {
            ws.write_string(row, 0, &run.name)?;
            ws.write_string(row, 1, run.series.to_string())?;
            num(ws, row, 2, Some(c.cycle as f64), &f.int)?;
            for (i, v) in cycle_numbers(c).into_iter().enumerate() {
                let col = 3 + i as ColNum;
                if col != seal_col {
                    num(ws, row, col, v, &f.fixed)?;
                }
            }
            ws.write_boolean(row, seal_col, c.seal_wear)?;
            num(ws, row, 22, c.accumulator_share, &f.share)?;
            row += 1;
        }
    }
    Ok(())
}

fn energy_table(ws: &mut Worksheet, a: &Analysis, l: &Labels, f: &Formats) -> Written {
    let w = &l.workbook;
    ws.write_string_with_format(0, 0, w.energy_title, &f.title)?;
    heads(ws, 2, 0, &w.energy_columns, &f.head)?;
    for (i, s) in a.series.iter().enumerate() {
        let row = 3 + i as RowNum;
        ws.write_string(row, 0, s.name.to_string())?;
        num(ws, row, 1, Some(s.runs as f64), &f.int)?;
        num(ws, row, 2, Some(s.cycles as f64), &f.int)?;
        num(ws, row, 3, s.mean_pump_energy_kj, &f.fixed)?;
        num(ws, row, 4, s.mean_accumulator_stored_kj, &f.fixed)?;
        num(ws, row, 5, s.mean_accumulator_returned_kj, &f.fixed)?;
        num(ws, row, 6, s.mean_accumulator_delivered_kj, &f.fixed)?;
        num(ws, row, 7, s.mean_accumulator_share, &f.share)?;
        num(ws, row, 8, Some(s.seal_wear_cycles as f64), &f.int)?;
    }
    Ok(())
}

fn run_table(ws: &mut Worksheet, a: &Analysis, l: &Labels, f: &Formats) -> Written {
    heads(ws, 0, 0, &l.workbook.run_columns, &f.head)?;
    ws.set_freeze_panes(1, 0)?;
    for (i, r) in a.runs.iter().enumerate() {
        let row = 1 + i as RowNum;
        ws.write_string(row, 0, &r.name)?;
        ws.write_string(row, 1, r.series.to_string())?;
        num(ws, row, 2, Some(r.rows as f64), &f.int)?;
        num(ws, row, 3, Some(r.cycles.len() as f64), &f.int)?;
        if let Some(d) = &r.damage {
            ws.write_string(row, 4, d)?;
        }
    }
    Ok(())
}

/// A metadata value as a number when it is one exactly (its text is the number's shortest
/// form, within Excel's 15 digits), else as the text recorded.
fn metadata_number(v: &str) -> Option<f64> {
    let x: f64 = v.parse().ok()?;
    let digits = v.chars().filter(char::is_ascii_digit).count();
    (x.is_finite() && x.to_string() == v && digits <= 15).then_some(x)
}

fn metadata_table(ws: &mut Worksheet, a: &Analysis, l: &Labels, f: &Formats) -> Written {
    heads(ws, 0, 0, &l.workbook.metadata_columns, &f.head)?;
    ws.set_freeze_panes(1, 0)?;
    let mut row: RowNum = 1;
    for r in &a.runs {
        for (k, v) in &r.metadata {
            ws.write_string(row, 0, &r.name)?;
            ws.write_string(row, 1, k)?;
            match metadata_number(v) {
                Some(x) => ws.write_number(row, 2, x)?,
                None => ws.write_string(row, 2, v)?,
            };
            row += 1;
        }
    }
    Ok(())
}

fn diagnosis_table(ws: &mut Worksheet, rows: &[ConditionRow], l: &Labels, f: &Formats) -> Written {
    heads(ws, 0, 0, &l.workbook.diagnosis_columns, &f.head)?;
    ws.set_freeze_panes(1, 0)?;
    let [without, with] = l.report.condition_series;
    for (i, d) in rows.iter().enumerate() {
        let row = 1 + i as RowNum;
        ws.write_string(row, 0, &d.run)?;
        ws.write_string(row, 1, if d.accumulator { with } else { without })?;
        ws.write_string(row, 2, &d.quantity)?;
        // SI values of every size (m^3/(s Pa) to Pa): in scientific notation.
        for (col, v) in [(3, d.estimate), (4, d.se), (5, d.nominal)] {
            num(ws, row, col, v, &f.p)?;
        }
        ws.write_string(row, 6, &d.unit)?;
        ws.write_string(row, 7, &d.verdict)?;
        ws.write_string(row, 8, &d.rule)?;
        ws.write_string(row, 9, &d.evidence)?;
        ws.write_string(row, 10, &d.action)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_numbers_are_numbers_only_when_exact() {
        assert_eq!(metadata_number("250"), Some(250.0));
        assert_eq!(metadata_number("0.02"), Some(0.02));
        assert_eq!(metadata_number("-1.5"), Some(-1.5));
        // Text that parses but would not read back as written.
        for text in ["on", "1e3", "0.50", "007", "", "NaN", "inf"] {
            assert_eq!(metadata_number(text), None, "{text}");
        }
        // A Unix time in ns has more digits than Excel keeps: it stays text.
        assert_eq!(metadata_number("1797498000123456789"), None);
    }

    #[test]
    fn a_name_not_ending_in_xlsx_is_refused_before_any_work() {
        for name in ["out.csv", "out", "out.xls", "out.xlsx.bak"] {
            let err = check_target(Path::new(name), true).expect_err(name);
            assert!(err.to_string().contains("must end in .xlsx"), "{err}");
        }
        let dir = tempfile::tempdir().expect("temp dir");
        check_target(&dir.path().join("Out.XLSX"), false).expect("a new .xlsx is fine");
    }
}

//! The language of everything hydrobench shows a user, and every label in it.
//!
//! [`Lang`] is the one language type of the workspace (the CLI's `--lang`, the report, the
//! figures, the printed tables). [`labels`] gives one [`Labels`] per language: every heading,
//! row name, caption, axis label and sentence of the report, the figures and the tables the
//! `hydrobench` commands print, English in `en.rs`, Russian in `ru.rs`. Numbers are
//! formatted by [`crate::number`].
//!
//! The label structs have no per-field docs: each field's English text in `en.rs` is what
//! it says, and its name says where it is shown.

use std::fmt;
use std::str::FromStr;

use crate::{Error, Result};

mod en;
mod ru;

/// The language of figure labels, report text and printed tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Lang {
    /// English (Excel's English names in the tables).
    #[default]
    En,
    /// Russian, as in the paper (decimal comma, the paper's row names).
    Ru,
}

impl Lang {
    /// The code: `"en"` or `"ru"`.
    pub fn code(self) -> &'static str {
        match self {
            Lang::En => "en",
            Lang::Ru => "ru",
        }
    }
}

impl FromStr for Lang {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "en" => Ok(Lang::En),
            "ru" => Ok(Lang::Ru),
            _ => Err(Error::Lang {
                found: s.to_owned(),
            }),
        }
    }
}

impl fmt::Display for Lang {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.code())
    }
}

/// The labels of `lang`.
pub fn labels(lang: Lang) -> &'static Labels {
    match lang {
        Lang::En => &en::LABELS,
        Lang::Ru => &ru::LABELS,
    }
}

/// Every label of one language.
#[allow(missing_docs)]
pub struct Labels {
    pub mpa: &'static str,
    /// The pressure units of `--units` ([`crate::units::PressureUnit`]).
    pub bar: &'static str,
    pub psi: &'static str,
    pub kj: &'static str,
    /// An undefined statistic in the printed tables (never NaN).
    pub not_available: &'static str,
    pub name: &'static str,
    pub value: &'static str,
    pub cycle: &'static str,
    pub mean: &'static str,
    pub stats: StatsLabels,
    pub comparison: ComparisonLabels,
    pub analysis: AnalysisLabels,
    pub key_figures: KeyFigureLabels,
    pub report: ReportLabels,
    pub captions: CaptionLabels,
    pub flags: FlagLabels,
    pub figures: FigureLabels,
    pub workbook: WorkbookLabels,
    pub design: DesignLabels,
}

/// The report's Design section (`hydrobench report --design DIR`).
#[allow(missing_docs)]
pub struct DesignLabels {
    pub heading: &'static str,
    pub caption: &'static str,
    /// Parameter, unit, baseline, chosen, min, max.
    pub parameter_columns: [&'static str; 6],
    /// Figure, baseline, chosen, 95 % interval.
    pub figure_columns: [&'static str; 4],
    pub mean_peak: &'static str,
    pub energy_share: &'static str,
    /// Constraint, value, status, source.
    pub constraint_columns: [&'static str; 4],
    pub kept: &'static str,
    pub broken: &'static str,
    pub active: &'static str,
    pub infeasible: &'static str,
    pub pareto_caption: &'static str,
    /// The Pareto figure: title, x, y, evaluated, front, baseline, chosen.
    pub pareto_words: [&'static str; 7],
}

/// Excel's Descriptive Statistics and Regression output (Table 1, Table 2): printed by
/// `hydrobench table1` / `table2` / `analyse` and used by the report's tables.
#[allow(missing_docs)]
pub struct StatsLabels {
    /// Table 1's rows in Excel's order. The Russian names are Excel's; the paper prints
    /// "Экцесс", a misspelling of "Эксцесс".
    pub table1_rows: [&'static str; 14],
    pub regression: &'static str,
    pub multiple_r: &'static str,
    pub r_square: &'static str,
    pub adjusted_r_square: &'static str,
    pub standard_error: &'static str,
    pub observations: &'static str,
    pub pearson: &'static str,
    pub pearson_p: &'static str,
    pub spearman: &'static str,
    pub spearman_p: &'static str,
    pub anova: &'static str,
    pub residual: &'static str,
    pub total: &'static str,
    /// ANOVA column heads: degrees of freedom, sum and mean of squares, F.
    pub anova_heads: [&'static str; 4],
    pub significance_f: &'static str,
    pub intercept: &'static str,
    pub coefficients: &'static str,
    pub t_stat: &'static str,
    pub p_value: &'static str,
    pub lower_95: &'static str,
    pub upper_95: &'static str,
}

/// The with/without-accumulator comparison printed by `hydrobench analyse`.
#[allow(missing_docs)]
pub struct ComparisonLabels {
    pub ratio_of_means: &'static str,
    pub ratio_interval: &'static str,
    pub welch_t: &'static str,
    pub welch_df: &'static str,
    pub welch_p: &'static str,
    pub anova_f: &'static str,
    pub anova_p: &'static str,
}

/// The rest of `hydrobench analyse`'s text.
#[allow(missing_docs)]
pub struct AnalysisLabels {
    pub cycles: &'static str,
    pub seal_wear_mark: &'static str,
    pub table1_heading: &'static str,
    pub energy_heading: &'static str,
    pub pump: &'static str,
    pub stored: &'static str,
    pub returned: &'static str,
    pub delivered: &'static str,
    pub accumulator_share: &'static str,
    pub seal_wear_cycles: &'static str,
    /// A run whose tare the analysis subtracted: `<run>: tare subtracted: p_piston 0.1506 MPa`.
    pub tare_subtracted: &'static str,
    pub peaks_compared: &'static str,
    pub pump_energy_saved: &'static str,
}

/// The key figures `hydrobench report` and `demo` print after Table 1.
#[allow(missing_docs)]
pub struct KeyFigureLabels {
    pub peak_ratio: &'static str,
    pub lift_energy_share: &'static str,
    pub model_vs_experiment: &'static str,
    pub multiple_r: &'static str,
    pub r_squared: &'static str,
    pub pearson: &'static str,
    pub spearman: &'static str,
    pub points: &'static str,
}

/// The HTML report's headings, table heads and texts.
#[allow(missing_docs)]
pub struct ReportLabels {
    pub title: &'static str,
    pub generated: &'static str,
    pub key_figures: &'static str,
    pub peak_ratio: &'static str,
    pub energy_share: &'static str,
    pub runs: &'static str,
    pub run: &'static str,
    pub series: &'static str,
    pub cycles: &'static str,
    pub no_metadata: &'static str,
    pub table1: &'static str,
    pub table2: &'static str,
    pub table1_caption: &'static str,
    pub table2_caption: &'static str,
    pub without: &'static str,
    pub with: &'static str,
    /// Excel's symbol for an undefined statistic, as in the paper's Table 1.
    pub excel_na: &'static str,
    /// The paper's Table 2 rows: Multiple R, R², Spearman, Pearson.
    pub table2_rows: [&'static str; 4],
    pub f_stat: &'static str,
    /// Where model and experiment differ: heading, caption, column heads (phase, samples,
    /// RMS, mean, share), the phases (lift, ringing, lowering, hold), what the paper's
    /// model lacks in each, and the sentence's start ("Most of the squared residual lies in").
    /// The condition of the stand (`hydrobench diagnose`): heading, caption, column heads
    /// (run, series, quantity, verdict, evidence, rule, action), the series' names.
    pub condition_heading: &'static str,
    pub condition_caption: &'static str,
    pub condition_columns: [&'static str; 7],
    pub condition_series: [&'static str; 2],
    pub residuals_heading: &'static str,
    pub residuals_caption: &'static str,
    pub residuals_columns: [&'static str; 5],
    pub phases: [&'static str; 4],
    pub phase_causes: [&'static str; 4],
    pub residuals_largest: &'static str,
    pub peaks_heading: &'static str,
    pub peak_mpa: &'static str,
    pub energy_heading: &'static str,
    pub lift_kj: &'static str,
    pub stored_kj: &'static str,
    pub returned_kj: &'static str,
    pub delivered_kj: &'static str,
    pub delivered_share: &'static str,
    pub flags: &'static str,
    pub no_flags: &'static str,
    pub quantity: &'static str,
    pub limit: &'static str,
    pub status: &'static str,
    pub meaning: &'static str,
    /// OK, warning, alarm.
    pub statuses: [&'static str; 3],
    pub figures: &'static str,
    /// "Figure" before a figure's number.
    pub figure: &'static str,
    pub definitions: &'static str,
    /// (term, definition) in display order; the log decrement's follows them.
    pub definitions_list: &'static [(&'static str, &'static str)],
    pub decrement_term: &'static str,
    pub decrement_definition: &'static str,
    /// The sentence on the limit in force: text before and after the number.
    pub decrement_limit: (&'static str, &'static str),
    pub traceability: &'static str,
    pub software: &'static str,
    pub inputs: &'static str,
    pub path: &'static str,
    pub size: &'static str,
    pub source: &'static str,
    pub not_available: &'static str,
}

/// Captions of the report's figures (`hydrobench report`).
#[allow(missing_docs)]
pub struct CaptionLabels {
    pub run: &'static str,
    pub peaks: &'static str,
    pub energy: &'static str,
    pub overlay: &'static str,
    pub scatter: &'static str,
    pub fig3: &'static str,
    pub fig4: &'static str,
    pub fig5: &'static str,
    pub sweep: &'static str,
}

/// The report's diagnostic flags.
#[allow(missing_docs)]
pub struct FlagLabels {
    pub decrement: &'static str,
    /// Model vs experiment left out for a run (the replay failed): quantity and message.
    pub comparison: &'static str,
    pub comparison_missing: &'static str,
    /// Quantity of the flag for the model's own figures (Fig. 4, 5) left out.
    pub model_figures: &'static str,
    /// Message of that flag (the reason follows).
    pub model_figures_missing: &'static str,
    pub seals_worn: &'static str,
    pub seals_ok: &'static str,
    pub peak: &'static str,
    pub relief_reached: &'static str,
    pub relief_below: &'static str,
    /// "cycle" in a flag's quantity ("..., run.mcap, cycle 3").
    pub cycle: &'static str,
}

/// Titles, axes and legends of the figures.
#[allow(missing_docs)]
pub struct FigureLabels {
    pub time_s: &'static str,
    pub phi_rad: &'static str,
    pub sin_beta: &'static str,
    pub fig3_title: &'static str,
    pub fig4_title: &'static str,
    pub fig5_title: &'static str,
    pub pressure_mpa: &'static str,
    pub without_acc: &'static str,
    pub with_acc: &'static str,
    pub acc_pressure: &'static str,
    pub run_title: &'static str,
    pub piston: &'static str,
    pub accumulator: &'static str,
    pub peaks: &'static str,
    pub lift: &'static str,
    pub lower: &'static str,
    pub hold: &'static str,
    pub box_title: &'static str,
    pub peak_mpa: &'static str,
    pub energy_title: &'static str,
    pub energy_kj: &'static str,
    pub lift_energy: &'static str,
    pub stored_energy: &'static str,
    pub returned_energy: &'static str,
    pub mve_title: &'static str,
    pub model: &'static str,
    pub experiment: &'static str,
    pub scatter_title: &'static str,
    pub experiment_mpa: &'static str,
    pub model_mpa: &'static str,
    /// Legend of the points of the model-vs-experiment scatter.
    pub samples: &'static str,
    pub regression: &'static str,
    pub identity: &'static str,
    pub sweep_title: &'static str,
    pub sweep_peak_title: &'static str,
    pub sweep_energy_title: &'static str,
    pub v0_l: &'static str,
    pub recovered_kj: &'static str,
    pub days_since_first: &'static str,
    pub trend_peak_ratio_title: &'static str,
    pub peak_ratio: &'static str,
    pub trend_peak_title: &'static str,
    pub trend_share_title: &'static str,
    pub energy_share: &'static str,
    pub trend_decrement_title: &'static str,
    pub log_decrement: &'static str,
    /// The precharge trend (`catalog --diagnose`): title and axis.
    pub trend_precharge_title: &'static str,
    pub precharge_mpa: &'static str,
    pub seal_wear_limit: &'static str,
}

/// The Excel workbook of `analyse --xlsx` and `report --xlsx`: sheet names (at most 31
/// characters, none of `[]:*?/\`), Excel's Regression headings the printed Table 2 leaves
/// out, and the column heads of the tables, each with its unit.
#[allow(missing_docs)]
pub struct WorkbookLabels {
    /// Table 1, Table 2, cycles, energy, runs, run metadata, diagnosis.
    pub sheets: [&'static str; 7],
    pub summary_output: &'static str,
    pub regression_statistics: &'static str,
    /// Excel's name of the regressor's row in the coefficients block.
    pub x_variable: &'static str,
    /// The line above Excel's Regression output: what y and x are, and their unit.
    pub table2_title: &'static str,
    pub correlation: &'static str,
    pub unit: &'static str,
    /// Per cycle: run, series, then one per `hydrobench_cycles::Cycle` field in its order.
    pub cycle_columns: [&'static str; 23],
    /// Per series: series, runs, cycles, the mean energies (pump, stored, returned,
    /// delivered), the mean share, the seal-wear cycles.
    pub energy_columns: [&'static str; 9],
    pub energy_title: &'static str,
    /// Pump energy saved by the accumulator per lift, in percent.
    pub pump_energy_saved_pct: &'static str,
    /// Per run: run, series, samples, cycles, what was not read.
    pub run_columns: [&'static str; 5],
    /// Run metadata: run, key, value.
    pub metadata_columns: [&'static str; 3],
    /// Diagnosis: run, series, quantity, estimate, standard error, nominal, unit, verdict,
    /// rule, evidence, action.
    pub diagnosis_columns: [&'static str; 11],
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lang_parses_codes_and_rejects_others_with_the_value() {
        assert_eq!("ru".parse::<Lang>().ok(), Some(Lang::Ru));
        assert_eq!(" EN ".parse::<Lang>().ok(), Some(Lang::En));
        let err = "de".parse::<Lang>().expect_err("must fail");
        assert!(err.to_string().contains("\"de\""), "{err}");
    }
}

//! What the report shows, as plain data: the caller maps the analysis' results into these
//! types (one field each where the analysis has the same quantity), then writes them with
//! [`crate::write_report`] and [`crate::write_summary`]. Nothing here recomputes a statistic
//! or re-decides a flag the analysis computed.

use crate::Lang;
use crate::i18n::labels;
use crate::number;
use crate::traceability::{InputFile, Software};

/// Excel's "Descriptive Statistics" (the rows of the paper's Table 1), computed by
/// `hydrobench_cycles::stats::descriptive`: its type, so the report shows those numbers as computed.
pub use hydrobench_cycles::stats::Descriptive as DescriptiveStats;

/// The paper's Table 1: the statistics of the per-cycle peak pressure \[MPa\] of both series.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Table1 {
    /// Series without the accumulator.
    pub without: DescriptiveStats,
    /// Series with the accumulator.
    pub with: DescriptiveStats,
}

/// The paper's Table 2: Excel's Regression output (Regression Statistics, ANOVA,
/// coefficients) and the Pearson and Spearman correlations of model against experiment,
/// computed by `hydrobench_cycles::stats::regression`: its type, so the report (the HTML,
/// `summary.json`, the workbook) shows those numbers as computed.
pub use hydrobench_cycles::stats::Regression as Table2;

/// A phase of the bench cycle in [`ResidualRow`] (as `hydrobench_analyse::residuals::Phase`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ResidualPhase {
    /// The valve open to lift.
    Lift,
    /// The first 2 s after a lift's valve closed.
    Ringing,
    /// The valve open to lower.
    Lowering,
    /// The valve closed, outside the ringing.
    Hold,
}

impl ResidualPhase {
    /// The position in the label tables ([`crate::i18n`]'s `phases`, `phase_causes`).
    pub fn index(self) -> usize {
        self as usize
    }
}

/// One diagnosed quantity of one run ("Condition of the stand"): what
/// `hydrobench diagnose` says, as plain data.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ConditionRow {
    /// The recording's file name.
    pub run: String,
    /// With the accumulator.
    pub accumulator: bool,
    /// The quantity's key (`log_decrement`, `c_visc`, `a_y`, `P0`, `d_ak`).
    pub quantity: String,
    /// Estimate (SI, `unit`), `None` when the data cannot tell.
    pub estimate: Option<f64>,
    /// Its standard error.
    pub se: Option<f64>,
    /// The value it is judged against.
    pub nominal: Option<f64>,
    /// SI unit.
    pub unit: String,
    /// `OK`, `INFO`, `UNKNOWN`, `WARN` or `ALARM`.
    pub verdict: String,
    /// The rule applied.
    pub rule: String,
    /// The numbers that decided it.
    pub evidence: String,
    /// What to do (empty when nothing).
    pub action: String,
}

/// Where model and experiment differ: the residuals (model - experiment) of one phase.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ResidualRow {
    /// The phase.
    pub phase: ResidualPhase,
    /// Samples in it.
    pub samples: usize,
    /// RMS residual \[MPa\].
    pub rms_mpa: f64,
    /// Mean residual, model - experiment \[MPa\].
    pub mean_mpa: f64,
    /// Its share of the total squared residual.
    pub share: f64,
}

/// Energies of one cycle \[J\].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CycleEnergy {
    /// Cycle number (1-based, as the analysis numbers them).
    pub cycle: u32,
    /// Hydraulic work delivered to the boom cylinder during the lift \[J\].
    pub lift_j: f64,
    /// Energy stored in the accumulator while lowering \[J\].
    pub stored_j: f64,
    /// Energy the accumulator's gas returned during the lift \[J\].
    pub returned_j: f64,
    /// Of it, the energy delivered into the line (the throttle took the rest) \[J\]: the
    /// share's numerator, as in the model.
    pub delivered_j: f64,
}

/// One per-cycle row of `summary.json` (and of the peak table).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CycleRow {
    /// `"without"` or `"with"` (the accumulator).
    pub series: String,
    /// The run (file) the cycle comes from.
    pub run: String,
    /// Cycle number (1-based within its run).
    pub cycle: u32,
    /// Peak piston-side pressure \[MPa\].
    pub peak_mpa: f64,
}

/// How a diagnostic flag came out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FlagStatus {
    /// Within limits.
    Ok,
    /// Worth a look.
    Warning,
    /// Out of limits: act.
    Alarm,
}

/// A diagnostic flag: a quantity, its value, the limit and what it means.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Flag {
    /// Outcome.
    pub status: FlagStatus,
    /// The quantity checked (shown escaped).
    pub quantity: String,
    /// Its value, formatted with unit.
    pub value: String,
    /// The limit it is compared with, formatted with unit.
    pub limit: String,
    /// What the outcome means.
    pub message: String,
}

/// The analysis' seal-wear decision for one cycle: the report shows it, never decides it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SealWear {
    /// Logarithmic decrement δ = ln(A_i / A_{i+1}) of the pressure oscillations.
    pub log_decrement: f64,
    /// Whether the analysis flagged the seals as worn (δ at or below `limit`).
    pub worn: bool,
    /// The limit the analysis applied (`CycleOptions::seal_wear_decrement`; the paper's
    /// repair limit 0.533 by default).
    pub limit: f64,
}

impl Flag {
    /// Seal wear as the analysis decided it: alarm when `seal.worn`, a warning when the
    /// decrement is not a number; the limit shown is the one the analysis applied.
    pub fn seal_wear(seal: SealWear, lang: Lang) -> Flag {
        let tx = &labels(lang).flags;
        let limit = format!("> {}", number::fixed(lang, seal.limit, 3));
        if !seal.log_decrement.is_finite() {
            return Flag {
                status: FlagStatus::Warning,
                quantity: tx.decrement.to_owned(),
                value: seal.log_decrement.to_string(),
                limit,
                message: labels(lang).report.not_available.to_owned(),
            };
        }
        let (status, message) = if seal.worn {
            (FlagStatus::Alarm, tx.seals_worn)
        } else {
            (FlagStatus::Ok, tx.seals_ok)
        };
        Flag {
            status,
            quantity: tx.decrement.to_owned(),
            value: number::fixed(lang, seal.log_decrement, 3),
            limit,
            message: message.to_owned(),
        }
    }

    /// Peak pressure against the relief-valve setting \[MPa\]: alarm when the peak reaches it
    /// (the relief valve then turns the flow's energy into heat).
    pub fn relief_valve(peak_mpa: f64, relief_mpa: f64, lang: Lang) -> Flag {
        Flag::relief_valve_in(peak_mpa, relief_mpa, lang, crate::units::PressureUnit::MPa)
    }

    /// [`Flag::relief_valve`] with the pressures shown in `unit`.
    pub fn relief_valve_in(
        peak_mpa: f64,
        relief_mpa: f64,
        lang: Lang,
        unit: crate::units::PressureUnit,
    ) -> Flag {
        let l = labels(lang);
        let over = peak_mpa >= relief_mpa;
        Flag {
            status: if over {
                FlagStatus::Alarm
            } else {
                FlagStatus::Ok
            },
            quantity: l.flags.peak.to_owned(),
            value: format!(
                "{} {}",
                number::fixed(lang, unit.from_mpa(peak_mpa), 2),
                unit.symbol(lang)
            ),
            limit: format!(
                "< {} {}",
                number::fixed(lang, unit.from_mpa(relief_mpa), 1),
                unit.symbol(lang)
            ),
            message: if over {
                l.flags.relief_reached
            } else {
                l.flags.relief_below
            }
            .to_owned(),
        }
    }
}

/// Metadata of one run (recording): shown as a key/value table, everything escaped.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct RunMeta {
    /// Run name (usually the file name).
    pub name: String,
    /// `"without"` or `"with"` (the accumulator), or empty when unknown.
    pub series: String,
    /// Number of cycles found.
    pub cycles: usize,
    /// Recording metadata in file order (operator, notes, stand, ...).
    pub metadata: Vec<(String, String)>,
}

/// A figure to embed: PNG bytes and a caption.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Caption under the figure (escaped).
    pub caption: String,
    /// PNG file content, as returned by the functions in [`crate::figures`].
    pub png: Vec<u8>,
}

/// Everything the report shows. Build it from the analysis results, then
/// [`crate::write_report`] and [`crate::write_summary`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Report {
    /// Language of all fixed text.
    pub lang: Lang,
    /// Title (escaped); empty for the default title.
    pub title: String,
    /// When the report was made, as text (the caller's clock; shown escaped).
    pub generated: String,
    /// The program and its version.
    pub software: Option<Software>,
    /// Every input file with its hash.
    pub inputs: Vec<InputFile>,
    /// Run metadata, one entry per recording.
    pub runs: Vec<RunMeta>,
    /// The unit the HTML shows pressures in (`--units`); every field stays in MPa.
    pub units: crate::units::PressureUnit,
    /// Table 1, when both series were analysed.
    pub table1: Option<Table1>,
    /// Table 2, when model and experiment were compared.
    pub table2: Option<Table2>,
    /// Where model and experiment differ, by phase (empty without a comparison).
    pub residuals: Vec<ResidualRow>,
    /// Mean peak without / mean peak with the accumulator (paper: 1.5-1.6).
    pub peak_ratio: Option<f64>,
    /// Energy delivered into the line by the accumulator / hydraulic work of the lift
    /// (paper: about 0.3).
    pub accumulator_energy_share: Option<f64>,
    /// Per-cycle peaks of every run.
    pub cycles: Vec<CycleRow>,
    /// Energies per cycle (series with the accumulator).
    pub energy: Vec<CycleEnergy>,
    /// Diagnostic flags.
    pub flags: Vec<Flag>,
    /// The condition of the stand per run (`hydrobench diagnose`), empty when not diagnosed.
    pub condition: Vec<ConditionRow>,
    /// The log-decrement limit at or below which the analysis flagged seal wear
    /// (`CycleOptions::seal_wear_decrement`), for the definitions; `None` leaves the
    /// number out.
    pub seal_wear_limit: Option<f64>,
    /// Figures in display order.
    pub figures: Vec<Figure>,
    /// The Design section (`hydrobench report --design DIR`), when given.
    pub design: Option<crate::design::DesignSection>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seal(log_decrement: f64, worn: bool, limit: f64) -> SealWear {
        SealWear {
            log_decrement,
            worn,
            limit,
        }
    }

    #[test]
    fn seal_wear_flag_follows_the_analysis_decision_and_shows_its_limit() {
        // The analysis flags δ ≤ its limit (analyse::cycles); the flag repeats that decision.
        assert_eq!(
            Flag::seal_wear(seal(0.533, true, 0.533), Lang::En).status,
            FlagStatus::Alarm
        );
        assert_eq!(
            Flag::seal_wear(seal(0.40, true, 0.533), Lang::Ru).status,
            FlagStatus::Alarm
        );
        assert_eq!(
            Flag::seal_wear(seal(0.60, false, 0.533), Lang::En).status,
            FlagStatus::Ok
        );
        assert_eq!(
            Flag::seal_wear(seal(f64::NAN, false, 0.533), Lang::En).status,
            FlagStatus::Warning
        );
        // A stricter limit in the analysis' options: 0.60 is worn there, and the flag says so
        // with that limit (the report used to re-decide with its own 0.533).
        let strict = Flag::seal_wear(seal(0.60, true, 0.65), Lang::Ru);
        assert_eq!(strict.status, FlagStatus::Alarm);
        assert_eq!(
            (strict.value.as_str(), strict.limit.as_str()),
            ("0,600", "> 0,650")
        );
    }
}

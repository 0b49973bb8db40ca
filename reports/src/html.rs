//! The HTML report: one self-contained `index.html` (figures as base64 data URIs, inline
//! CSS, no scripts, a Content-Security-Policy that forbids them anyway).
//!
//! Every string that can come from a recording or the command line (run names, operator,
//! notes, metadata keys and values, file paths, flag texts, figure captions) passes through
//! [`escape`]; only the crate's own fixed labels are written as markup.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;

use crate::i18n::num;
use crate::traceability::{InputFile, Software};
use crate::{Lang, Result};

/// Excel's Descriptive Statistics of one series (the rows of the paper's Table 1).
///
/// Field names and optionality are those of `hydrobench_analyse::stats::Descriptive`, so
/// the mapping is one field each and both serialise to the same JSON.
///
/// Definitions as in Excel: standard error s/√n, sample variance s² with n − 1,
/// kurtosis KURT (excess), skewness SKEW, range max − min, confidence level
/// t(0.975, n − 1) s/√n.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DescriptiveStats {
    /// Mean.
    pub mean: f64,
    /// Standard error of the mean; `None` where Excel prints an error (too few values, s = 0).
    pub standard_error: Option<f64>,
    /// Median.
    pub median: f64,
    /// Mode; `None` when no value repeats (Excel prints #N/A).
    pub mode: Option<f64>,
    /// Sample standard deviation s; `None` where Excel prints an error (too few values, s = 0).
    pub standard_deviation: Option<f64>,
    /// Sample variance s²; `None` where Excel prints an error (too few values, s = 0).
    pub sample_variance: Option<f64>,
    /// Excess kurtosis (Excel KURT); `None` where Excel prints an error (too few values, s = 0).
    pub kurtosis: Option<f64>,
    /// Skewness (Excel SKEW); `None` where Excel prints an error (too few values, s = 0).
    pub skewness: Option<f64>,
    /// Maximum − minimum.
    pub range: f64,
    /// Minimum.
    pub minimum: f64,
    /// Maximum.
    pub maximum: f64,
    /// Sum.
    pub sum: f64,
    /// Number of values n.
    pub count: usize,
    /// Half-width of the 95 % confidence interval of the mean; `None` where Excel prints an error (too few values, s = 0).
    pub confidence_level_95: Option<f64>,
}

/// The paper's Table 1: the statistics of the per-cycle peak pressure \[MPa\] of both series.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Table1 {
    /// Series without the accumulator.
    pub without: DescriptiveStats,
    /// Series with the accumulator.
    pub with: DescriptiveStats,
}

/// The paper's Table 2: regression and correlation of model against experiment.
///
/// Field names are those of `hydrobench_analyse::stats::Regression` (a subset).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Table2 {
    /// Excel's "Multiple R" (the paper's "regression coefficient"), |Pearson r|.
    pub multiple_r: f64,
    /// R².
    pub r_squared: f64,
    /// Spearman's rank correlation.
    pub spearman: f64,
    /// Pearson's correlation.
    pub pearson: f64,
    /// Number of pairs n.
    pub observations: usize,
    /// Regression ANOVA F (`None` for a perfect fit, Excel's #NUM!).
    pub f: Option<f64>,
    /// P(F(1, n − 2) > F), Excel's "Significance F" (`None` for a perfect fit).
    pub significance_f: Option<f64>,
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

/// Limit of the logarithmic decrement of pressure oscillations below which the seals are
/// worn out and the cylinder goes to repair (paper, introduction, ref. \[1\]).
pub const SEAL_WEAR_LOG_DECREMENT: f64 = 0.533;

impl Flag {
    /// Seal wear from the logarithmic decrement δ = ln(A_i / A_{i+1}) of the pressure
    /// oscillations: alarm when δ ≤ 0.533 ([`SEAL_WEAR_LOG_DECREMENT`]).
    pub fn seal_wear(log_decrement: f64, lang: Lang) -> Flag {
        let worn = log_decrement <= SEAL_WEAR_LOG_DECREMENT;
        if !log_decrement.is_finite() {
            return Flag {
                status: FlagStatus::Warning,
                quantity: words(lang).defs[13].0.to_owned(),
                value: log_decrement.to_string(),
                limit: format!("> {}", num(lang, SEAL_WEAR_LOG_DECREMENT, 3)),
                message: words(lang).not_available.to_owned(),
            };
        }
        let (quantity, message) = match (lang, worn) {
            (Lang::En, true) => (
                "Logarithmic decrement of pressure oscillations",
                "at or below the repair limit: seals worn, repair the cylinder",
            ),
            (Lang::En, false) => (
                "Logarithmic decrement of pressure oscillations",
                "above the repair limit: seals in order",
            ),
            (Lang::Ru, true) => (
                "Логарифмический декремент колебаний давления",
                "не выше предельного: уплотнения изношены, цилиндр в ремонт",
            ),
            (Lang::Ru, false) => (
                "Логарифмический декремент колебаний давления",
                "выше предельного: уплотнения в норме",
            ),
        };
        Flag {
            status: if worn {
                FlagStatus::Alarm
            } else {
                FlagStatus::Ok
            },
            quantity: quantity.to_owned(),
            value: num(lang, log_decrement, 3),
            limit: format!("> {}", num(lang, SEAL_WEAR_LOG_DECREMENT, 3)),
            message: message.to_owned(),
        }
    }

    /// Peak pressure against the relief-valve setting \[MPa\]: alarm when the peak reaches it
    /// (the relief valve then turns the flow's energy into heat).
    pub fn relief_valve(peak_mpa: f64, relief_mpa: f64, lang: Lang) -> Flag {
        let over = peak_mpa >= relief_mpa;
        let (quantity, message) = match (lang, over) {
            (Lang::En, true) => ("Maximum peak pressure", "reaches the relief-valve setting"),
            (Lang::En, false) => ("Maximum peak pressure", "below the relief-valve setting"),
            (Lang::Ru, true) => (
                "Максимальное пиковое давление",
                "достигает давления настройки предохранительного клапана",
            ),
            (Lang::Ru, false) => (
                "Максимальное пиковое давление",
                "ниже давления настройки предохранительного клапана",
            ),
        };
        let unit = if lang == Lang::Ru { "МПа" } else { "MPa" };
        Flag {
            status: if over {
                FlagStatus::Alarm
            } else {
                FlagStatus::Ok
            },
            quantity: quantity.to_owned(),
            value: format!("{} {unit}", num(lang, peak_mpa, 2)),
            limit: format!("< {} {unit}", num(lang, relief_mpa, 1)),
            message: message.to_owned(),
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
/// [`write_report`] and [`crate::write_summary`].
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
    /// Table 1, when both series were analysed.
    pub table1: Option<Table1>,
    /// Table 2, when model and experiment were compared.
    pub table2: Option<Table2>,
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
    /// Figures in display order.
    pub figures: Vec<Figure>,
}

/// Writes `dir/index.html` (creating `dir`); returns its path.
pub fn write_report(dir: &Path, report: &Report) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).map_err(|source| crate::Error::Io {
        action: "creating",
        path: dir.display().to_string(),
        source,
    })?;
    let path = dir.join("index.html");
    crate::write_file(&path, render(report).as_bytes())?;
    Ok(path)
}

/// HTML-escapes `s` for text and attribute values: `& < > " '`.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// `v` with `sig` significant digits (at least the integer digits), locale separator.
fn sig(lang: Lang, v: f64, sig: i32) -> String {
    if !v.is_finite() {
        return v.to_string();
    }
    if v == 0.0 {
        return num(lang, 0.0, (sig - 1).max(0) as usize);
    }
    let magnitude = v.abs().log10().floor() as i32;
    let decimals = (sig - 1 - magnitude).clamp(0, 12) as usize;
    num(lang, v, decimals)
}

struct Words {
    title: &'static str,
    generated: &'static str,
    key_figures: &'static str,
    peak_ratio: &'static str,
    energy_share: &'static str,
    runs: &'static str,
    run: &'static str,
    series: &'static str,
    cycles: &'static str,
    value: &'static str,
    no_metadata: &'static str,
    table1_caption: &'static str,
    table2_caption: &'static str,
    name: &'static str,
    without: &'static str,
    with: &'static str,
    rows1: [&'static str; 14],
    na: &'static str,
    rows2: [&'static str; 4],
    observations: &'static str,
    f_stat: &'static str,
    significance_f: &'static str,
    peaks_caption: &'static str,
    peak_mpa: &'static str,
    energy_caption: &'static str,
    cycle: &'static str,
    lift_kj: &'static str,
    stored_kj: &'static str,
    returned_kj: &'static str,
    delivered_kj: &'static str,
    delivered_share: &'static str,
    total: &'static str,
    flags: &'static str,
    no_flags: &'static str,
    quantity: &'static str,
    limit: &'static str,
    status: &'static str,
    meaning: &'static str,
    statuses: [&'static str; 3],
    figures: &'static str,
    definitions: &'static str,
    defs: &'static [(&'static str, &'static str)],
    traceability: &'static str,
    software: &'static str,
    inputs: &'static str,
    path: &'static str,
    size: &'static str,
    source: &'static str,
    not_available: &'static str,
}

static EN: Words = Words {
    title: "Boom-lift test stand: pressure, energy and model report",
    generated: "Generated",
    key_figures: "Key figures",
    peak_ratio: "Peak ratio (mean peak without / with accumulator; paper: 1.5-1.6)",
    energy_share: "Accumulator energy share (delivered into the line / lift work; paper: about 30 %)",
    runs: "Runs and their metadata",
    run: "Run",
    series: "Series",
    cycles: "Cycles",
    value: "Value",
    no_metadata: "no metadata recorded",
    table1_caption: "System pressure analysis statistics without and with accumulator (per-cycle peak pressure, MPa)",
    table2_caption: "Coefficients obtained in the course of analysis of variance and correlation (model vs experiment)",
    name: "Name",
    without: "Without accumulator",
    with: "With accumulator",
    rows1: [
        "Mean",
        "Standard Error",
        "Median",
        "Mode",
        "Standard Deviation",
        "Sample Variance",
        "Kurtosis",
        "Skewness",
        "Range",
        "Minimum",
        "Maximum",
        "Sum",
        "Count",
        "Confidence Level(95.0%)",
    ],
    na: "#N/A",
    rows2: [
        "Regression coefficient (Multiple R)",
        "R-square",
        "Spearman coefficient",
        "Pearson coefficient",
    ],
    observations: "Observations",
    f_stat: "F",
    significance_f: "Significance F",
    peaks_caption: "Per-cycle peak pressure",
    peak_mpa: "peak, MPa",
    energy_caption: "Energy per cycle (with accumulator)",
    cycle: "Cycle",
    lift_kj: "Lift work, kJ",
    stored_kj: "Stored when lowering, kJ",
    returned_kj: "Returned by the gas on lift, kJ",
    delivered_kj: "Delivered into the line, kJ",
    delivered_share: "Delivered / lift work",
    total: "Total",
    flags: "Diagnostic flags",
    no_flags: "no flags computed",
    quantity: "Quantity",
    limit: "Limit",
    status: "Status",
    meaning: "Conclusion",
    statuses: ["OK", "warning", "ALARM"],
    figures: "Figures",
    definitions: "Definitions",
    defs: &[
        (
            "p, piston-side pressure [MPa]",
            "Pressure in the line to the piston side of the boom cylinder (sensor role p_piston).",
        ),
        (
            "P_A, accumulator pressure [MPa]",
            "Gas-side pressure of the hydropneumatic accumulator (sensor role p_accumulator).",
        ),
        (
            "φ, boom angle [rad]",
            "Angle of rotation of the boom about its pivot O1 (paper, Fig. 2 and eq. 1).",
        ),
        (
            "sin β",
            "Sine of the angle between the boom cylinder and the boom, from the triangle O1DC (paper, eq. 3); l sin β is the cylinder's moment arm.",
        ),
        (
            "Cycle",
            "One lift, hold and lower of the load; its phases are shaded in the run figures.",
        ),
        (
            "Peak pressure of a cycle [MPa]",
            "Maximum of p within the cycle; Tables 1 and 2 are statistics of these peaks.",
        ),
        (
            "Table 1 statistics",
            "Excel's Descriptive Statistics: standard error s/√n, sample variance s² with n − 1, kurtosis = Excel KURT (excess), skewness = Excel SKEW, range = max − min, confidence level = t(0.975, n − 1) · s/√n, mode #N/A when no value repeats.",
        ),
        (
            "Table 2 coefficients",
            "Multiple R = |Pearson r| of the regression of model peaks on experiment peaks, R² its square, Spearman = rank correlation, Pearson = linear correlation of the paired cycle peaks.",
        ),
        (
            "Peak ratio",
            "Mean cycle peak without the accumulator divided by the mean cycle peak with it.",
        ),
        (
            "Lift work [kJ]",
            "Hydraulic work delivered to the piston side of the boom cylinder during the lift.",
        ),
        (
            "Stored energy [kJ]",
            "Energy taken up by the accumulator while the loaded boom is lowered.",
        ),
        (
            "Returned energy [kJ]",
            "Energy the accumulator delivers through the throttle into the pressure line on the next lift.",
        ),
        (
            "Accumulator energy share",
            "Returned energy divided by the lift work, over all cycles.",
        ),
        (
            "Logarithmic decrement δ",
            "ln(A_i / A_{i+1}) of successive pressure oscillation amplitudes; δ ≤ 0.533 means worn seals (repair limit).",
        ),
    ],
    traceability: "Traceability",
    software: "Software",
    inputs: "Inputs",
    path: "File",
    size: "Bytes",
    source: "The statistics follow Excel's Data Analysis tools, as the paper's tables do.",
    not_available: "not available",
};

static RU: Words = Words {
    title: "Стенд механизма подъёма стрелы: давление, энергия, модель",
    generated: "Создан",
    key_figures: "Основные показатели",
    peak_ratio: "Отношение пиковых давлений (среднее без / с аккумулятором; в статье 1,5-1,6)",
    energy_share: "Доля энергии аккумулятора (отданная в линию / работа подъёма; в статье около 30 %)",
    runs: "Запуски и их метаданные",
    run: "Запуск",
    series: "Серия",
    cycles: "Циклов",
    value: "Значение",
    no_metadata: "метаданные не записаны",
    table1_caption: "Статистические данные анализа давления системы без аккумулятора и с аккумулятором (пиковое давление за цикл, МПа)",
    table2_caption: "Коэффициенты, полученные в ходе дисперсионного и корреляционного анализа (модель и эксперимент)",
    name: "Название",
    without: "Без аккумулятора",
    with: "С аккумулятором",
    rows1: [
        "Среднее",
        "Стандартная ошибка",
        "Медиана",
        "Мода",
        "Стандартное отклонение",
        "Дисперсия выборки",
        "Эксцесс",
        "Асимметричность",
        "Интервал",
        "Минимум",
        "Максимум",
        "Сумма",
        "Счет",
        "Уровень надежности(95,0%)",
    ],
    na: "#Н/Д",
    rows2: [
        "Коэффициент регрессии",
        "R-квадрат",
        "Коэффициент Спирмена",
        "Коэффициент Пирсона",
    ],
    observations: "Наблюдения",
    f_stat: "F",
    significance_f: "Значимость F",
    peaks_caption: "Пиковое давление по циклам",
    peak_mpa: "пик, МПа",
    energy_caption: "Энергия за цикл (с аккумулятором)",
    cycle: "Цикл",
    lift_kj: "Работа подъёма, кДж",
    stored_kj: "Запасено при опускании, кДж",
    returned_kj: "Возвращено газом при подъёме, кДж",
    delivered_kj: "Отдано в линию, кДж",
    delivered_share: "Отдано / работа подъёма",
    total: "Итого",
    flags: "Диагностические признаки",
    no_flags: "признаки не вычислялись",
    quantity: "Величина",
    limit: "Предел",
    status: "Состояние",
    meaning: "Вывод",
    statuses: ["норма", "внимание", "ТРЕВОГА"],
    figures: "Графики",
    definitions: "Определения",
    defs: &[
        (
            "p, давление в поршневой полости [МПа]",
            "Давление в гидролинии поршневой полости гидроцилиндра подъёма стрелы (датчик p_piston).",
        ),
        (
            "P_A, давление в аккумуляторе [МПа]",
            "Давление газа в пневмогидравлическом аккумуляторе (датчик p_accumulator).",
        ),
        (
            "φ, угол поворота стрелы [рад]",
            "Угол поворота стрелы относительно шарнира O1 (рис. 2 и уравнение 1 статьи).",
        ),
        (
            "sin β",
            "Синус угла между гидроцилиндром и стрелой из треугольника O1DC (уравнение 3); l sin β — плечо силы цилиндра.",
        ),
        (
            "Цикл",
            "Один подъём, удержание и опускание груза; фазы закрашены на графиках запусков.",
        ),
        (
            "Пиковое давление цикла [МПа]",
            "Максимум p в пределах цикла; таблицы 1 и 2 построены по этим пикам.",
        ),
        (
            "Показатели таблицы 1",
            "Описательная статистика Excel: стандартная ошибка s/√n, дисперсия выборки s² с n − 1, эксцесс = КУРТ (ЭКСЦЕСС) Excel, асимметричность = СКОС Excel, интервал = макс − мин, уровень надёжности = t(0,975; n − 1) · s/√n, мода #Н/Д, если значения не повторяются.",
        ),
        (
            "Коэффициенты таблицы 2",
            "Коэффициент регрессии = |r Пирсона| регрессии пиков модели на пики эксперимента, R-квадрат — его квадрат, Спирмен — ранговая корреляция, Пирсон — линейная корреляция парных пиков циклов.",
        ),
        (
            "Отношение пиковых давлений",
            "Средний пик цикла без аккумулятора, делённый на средний пик с аккумулятором.",
        ),
        (
            "Работа подъёма [кДж]",
            "Гидравлическая работа, подведённая к поршневой полости гидроцилиндра стрелы при подъёме.",
        ),
        (
            "Запасённая энергия [кДж]",
            "Энергия, принятая аккумулятором при опускании стрелы с грузом.",
        ),
        (
            "Возвращённая энергия [кДж]",
            "Энергия, отданная аккумулятором через дроссель в напорную линию при следующем подъёме.",
        ),
        (
            "Доля энергии аккумулятора",
            "Возвращённая энергия, делённая на работу подъёма, по всем циклам.",
        ),
        (
            "Логарифмический декремент δ",
            "ln(A_i / A_{i+1}) последовательных амплитуд колебаний давления; δ ≤ 0,533 означает износ уплотнений (предел ремонта).",
        ),
    ],
    traceability: "Прослеживаемость",
    software: "Программа",
    inputs: "Исходные файлы",
    path: "Файл",
    size: "Байт",
    source: "Статистика вычислена так же, как в пакете анализа Excel, которым построены таблицы статьи.",
    not_available: "нет данных",
};

fn words(lang: Lang) -> &'static Words {
    match lang {
        Lang::En => &EN,
        Lang::Ru => &RU,
    }
}

const CSS: &str = "body{font-family:'DejaVu Sans',Arial,sans-serif;margin:2em auto;max-width:1250px;padding:0 1em;color:#222}\
h1{font-size:1.6em}h2{margin-top:1.6em;border-bottom:1px solid #ccc}\
table{border-collapse:collapse;margin:.6em 0;min-width:34em}th,td{border:1px solid #999;padding:.25em .6em}\
th{background:#eee}tr th:first-child{text-align:left}td.num{text-align:right;white-space:nowrap;font-variant-numeric:tabular-nums}\
caption{caption-side:top;text-align:left;font-weight:bold;padding:.3em 0}\
figure{margin:1.2em 0}img{max-width:100%;height:auto;border:1px solid #ddd}\
.ok{color:#176b2c}.warning{color:#9a6a00}.alarm{color:#b00020;font-weight:bold}\
dt{font-weight:bold;margin-top:.5em}code{word-break:break-all}";

/// The report as one HTML document.
pub fn render(report: &Report) -> String {
    let lang = report.lang;
    let w = words(lang);
    let mut h = String::with_capacity(1 << 20);
    let title = if report.title.is_empty() {
        w.title.to_owned()
    } else {
        report.title.clone()
    };
    // Writing into a String cannot fail; the results of write! are ignored below.
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"{}\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; style-src 'unsafe-inline'\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        lang.code(),
        escape(&title),
        escape(&title)
    );
    if !report.generated.is_empty() {
        let _ = writeln!(h, "<p>{}: {}</p>", w.generated, escape(&report.generated));
    }

    // Key figures.
    let _ = writeln!(
        h,
        "<h2 id=\"key-figures\">{}</h2>\n<table id=\"key-figures-table\">",
        w.key_figures
    );
    let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or(w.not_available.to_owned(), f);
    let _ = writeln!(
        h,
        "<tr><th>{}</th><td class=\"num\">{}</td></tr>",
        w.peak_ratio,
        opt(report.peak_ratio, &|v| sig(lang, v, 3))
    );
    let _ = writeln!(
        h,
        "<tr><th>{}</th><td class=\"num\">{}</td></tr>\n</table>",
        w.energy_share,
        opt(report.accumulator_energy_share, &|v| format!(
            "{} %",
            num(lang, 100.0 * v, 1)
        ))
    );

    // Runs and metadata.
    let _ = writeln!(h, "<h2 id=\"runs\">{}</h2>", w.runs);
    for (i, run) in report.runs.iter().enumerate() {
        let _ = writeln!(
            h,
            "<table class=\"run-meta\" id=\"run-{i}\">\n<caption>{} {}</caption>\n\
             <tr><th>{}</th><td>{}</td></tr>\n<tr><th>{}</th><td class=\"num\">{}</td></tr>",
            w.run,
            escape(&run.name),
            w.series,
            escape(&series_name(lang, &run.series)),
            w.cycles,
            run.cycles
        );
        if run.metadata.is_empty() {
            let _ = writeln!(h, "<tr><td colspan=\"2\">{}</td></tr>", w.no_metadata);
        }
        for (k, v) in &run.metadata {
            let _ = writeln!(h, "<tr><th>{}</th><td>{}</td></tr>", escape(k), escape(v));
        }
        h.push_str("</table>\n");
    }

    // Table 1.
    if let Some(t1) = &report.table1 {
        let _ = writeln!(
            h,
            "<h2 id=\"table1\">{}</h2>\n<table id=\"table1-table\">\n<caption>{}</caption>\n\
             <tr><th></th><th>{}</th><th>{}</th></tr>\n<tr><th>{}</th><th colspan=\"2\">{}</th></tr>",
            table_word(lang, 1),
            w.table1_caption,
            w.without,
            w.with,
            w.name,
            w.value
        );
        let na = |v: Option<f64>, digits| v.map_or(w.na.to_owned(), |v| sig(lang, v, digits));
        let rows = |s: &DescriptiveStats| -> [String; 14] {
            [
                sig(lang, s.mean, 5),
                na(s.standard_error, 4),
                sig(lang, s.median, 5),
                na(s.mode, 5),
                na(s.standard_deviation, 5),
                na(s.sample_variance, 5),
                na(s.kurtosis, 4),
                na(s.skewness, 4),
                sig(lang, s.range, 5),
                sig(lang, s.minimum, 5),
                sig(lang, s.maximum, 5),
                sig(lang, s.sum, 6),
                s.count.to_string(),
                na(s.confidence_level_95, 4),
            ]
        };
        let (a, b) = (rows(&t1.without), rows(&t1.with));
        for (i, name) in w.rows1.iter().enumerate() {
            let _ = writeln!(
                h,
                "<tr><th>{name}</th><td class=\"num\">{}</td><td class=\"num\">{}</td></tr>",
                a[i], b[i]
            );
        }
        h.push_str("</table>\n");
    }

    // Table 2.
    if let Some(t2) = &report.table2 {
        let _ = writeln!(
            h,
            "<h2 id=\"table2\">{}</h2>\n<table id=\"table2-table\">\n<caption>{}</caption>\n\
             <tr><th>{}</th><th>{}</th></tr>",
            table_word(lang, 2),
            w.table2_caption,
            w.name,
            w.value
        );
        for (name, v) in w
            .rows2
            .iter()
            .zip([t2.multiple_r, t2.r_squared, t2.spearman, t2.pearson])
        {
            let _ = writeln!(
                h,
                "<tr><th>{name}</th><td class=\"num\">{}</td></tr>",
                sig(lang, v, 4)
            );
        }
        let _ = writeln!(
            h,
            "<tr><th>{}</th><td class=\"num\">{}</td></tr>",
            w.observations, t2.observations
        );
        if let Some(f) = t2.f {
            let _ = writeln!(
                h,
                "<tr><th>{}</th><td class=\"num\">{}</td></tr>",
                w.f_stat,
                sig(lang, f, 4)
            );
        }
        if let Some(p) = t2.significance_f {
            let _ = writeln!(
                h,
                "<tr><th>{}</th><td class=\"num\">{}</td></tr>",
                w.significance_f,
                exp(lang, p)
            );
        }
        h.push_str("</table>\n");
    }

    // Per-cycle peaks: one row per cycle number, one column per run.
    if !report.cycles.is_empty() {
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
            w.peaks_caption, w.cycle
        );
        for (run, series) in &runs {
            let _ = write!(
                h,
                "<th>{}<br>{}, {}</th>",
                escape(run),
                escape(&series_name(lang, series)),
                w.peak_mpa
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
                    .map_or(String::new(), |c| num(lang, c.peak_mpa, 3));
                let _ = write!(h, "<td class=\"num\">{cell}</td>");
            }
            h.push_str("</tr>\n");
        }
        h.push_str("</table>\n");
    }

    // Energy.
    if !report.energy.is_empty() {
        let _ = writeln!(
            h,
            "<h2 id=\"energy\">{}</h2>\n<table id=\"energy-table\">\n\
             <tr><th>{}</th><th>{}</th><th>{}</th><th>{}</th><th>{}</th><th>{}</th></tr>",
            w.energy_caption,
            w.cycle,
            w.lift_kj,
            w.stored_kj,
            w.returned_kj,
            w.delivered_kj,
            w.delivered_share
        );
        let row = |label: String, e: &CycleEnergy| {
            let share = if e.lift_j != 0.0 {
                format!("{} %", num(lang, 100.0 * e.delivered_j / e.lift_j, 1))
            } else {
                "—".to_owned()
            };
            let kj = |j: f64| format!("<td class=\"num\">{}</td>", num(lang, j / 1e3, 3));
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
        h.push_str(&row(w.total.to_owned(), &total));
        h.push_str("</table>\n");
    }

    // Flags.
    let _ = writeln!(h, "<h2 id=\"flags\">{}</h2>", w.flags);
    if report.flags.is_empty() {
        let _ = writeln!(h, "<p>{}</p>", w.no_flags);
    } else {
        let _ = writeln!(
            h,
            "<table id=\"flags-table\">\n<tr><th>{}</th><th>{}</th><th>{}</th><th>{}</th><th>{}</th></tr>",
            w.status, w.quantity, w.value, w.limit, w.meaning
        );
        for f in &report.flags {
            let (class, label) = match f.status {
                FlagStatus::Ok => ("ok", w.statuses[0]),
                FlagStatus::Warning => ("warning", w.statuses[1]),
                FlagStatus::Alarm => ("alarm", w.statuses[2]),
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

    // Figures.
    if !report.figures.is_empty() {
        let _ = writeln!(h, "<h2 id=\"figures\">{}</h2>", w.figures);
        let b64 = base64::engine::general_purpose::STANDARD;
        for (i, f) in report.figures.iter().enumerate() {
            let cap = escape(&f.caption);
            let _ = writeln!(
                h,
                "<figure id=\"figure-{}\"><img src=\"data:image/png;base64,{}\" alt=\"{cap}\">\
                 <figcaption>{}. {cap}</figcaption></figure>",
                i + 1,
                b64.encode(&f.png),
                figure_word(lang, i + 1)
            );
        }
    }

    // Definitions.
    let _ = writeln!(h, "<h2 id=\"definitions\">{}</h2>\n<dl>", w.definitions);
    for (term, def) in w.defs {
        let _ = writeln!(h, "<dt>{term}</dt><dd>{def}</dd>");
    }
    h.push_str("</dl>\n");

    // Traceability.
    let _ = writeln!(h, "<h2 id=\"traceability\">{}</h2>", w.traceability);
    if let Some(sw) = &report.software {
        let _ = writeln!(
            h,
            "<table id=\"software-table\">\n<caption>{}</caption>\n<tr><th>{}</th><td>{} {}</td></tr>",
            w.software,
            w.software,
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
        w.inputs, w.path, w.size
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
    let _ = writeln!(h, "</table>\n<p>{}</p>\n</body>\n</html>", w.source);
    h
}

fn series_name(lang: Lang, key: &str) -> String {
    let w = words(lang);
    match key {
        "without" => w.without.to_owned(),
        "with" => w.with.to_owned(),
        other => other.to_owned(),
    }
}

fn table_word(lang: Lang, n: u32) -> &'static str {
    match (lang, n) {
        (Lang::En, 1) => "Table 1",
        (Lang::En, _) => "Table 2",
        (Lang::Ru, 1) => "Таблица 1",
        (Lang::Ru, _) => "Таблица 2",
    }
}

fn figure_word(lang: Lang, n: usize) -> String {
    match lang {
        Lang::En => format!("Figure {n}"),
        Lang::Ru => format!("Рисунок {n}"),
    }
}

/// A small probability in scientific notation, e.g. `1.2E-06` (Excel's style).
fn exp(lang: Lang, v: f64) -> String {
    let s = format!("{v:.2E}");
    match lang {
        Lang::En => s,
        Lang::Ru => s.replace('.', ","),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_covers_markup_and_quotes() {
        assert_eq!(
            escape("<script>alert('x')</script> & \"q\""),
            "&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt; &amp; &quot;q&quot;"
        );
    }

    #[test]
    fn significant_digits_follow_the_paper() {
        // The paper prints 17,933 / 0,3092 / 1,0255 / 0,09976 (Table 1, "without").
        assert_eq!(sig(Lang::Ru, 17.93281818, 5), "17,933");
        assert_eq!(sig(Lang::Ru, 0.309207, 4), "0,3092");
        assert_eq!(sig(Lang::En, 1.025513, 5), "1.0255");
        assert_eq!(sig(Lang::En, 0.0997612, 4), "0.09976");
        assert_eq!(sig(Lang::En, 197.266, 6), "197.266");
    }

    #[test]
    fn seal_wear_alarm_at_and_below_the_paper_limit() {
        assert_eq!(Flag::seal_wear(0.533, Lang::En).status, FlagStatus::Alarm);
        assert_eq!(Flag::seal_wear(0.40, Lang::Ru).status, FlagStatus::Alarm);
        assert_eq!(Flag::seal_wear(0.60, Lang::En).status, FlagStatus::Ok);
        assert_eq!(
            Flag::seal_wear(f64::NAN, Lang::En).status,
            FlagStatus::Warning
        );
    }
}

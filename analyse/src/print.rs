//! Printed tables: the row names of the paper's Table 1 and Table 2 (Russian, as Excel's
//! Russian Data Analysis tool pack prints them, or English) and number formatting.
//!
//! Numbers are printed with 7 significant digits (enough to round to every precision the
//! paper prints), with a decimal comma in Russian as in the paper. An undefined statistic
//! prints as `n/a` (`н/д`), never as NaN.

use std::fmt::Write as _;

use crate::stats::{Comparison, Descriptive, Regression};

/// Language of the printed row names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Lang {
    /// English (Excel's English names).
    #[default]
    En,
    /// Russian (the paper's and Excel's Russian names, decimal comma).
    Ru,
}

impl std::str::FromStr for Lang {
    type Err = String;
    fn from_str(s: &str) -> Result<Lang, String> {
        match s.to_ascii_lowercase().as_str() {
            "en" => Ok(Lang::En),
            "ru" => Ok(Lang::Ru),
            other => Err(format!(
                "unknown language {other:?}: expected \"ru\" or \"en\""
            )),
        }
    }
}

/// A number with 7 significant digits (scientific below 1e-4 or from 1e9; whole numbers
/// without decimals), `n/a` for None.
pub fn number(v: Option<f64>, lang: Lang) -> String {
    let Some(v) = v.filter(|v| v.is_finite()) else {
        return match lang {
            Lang::En => "n/a".to_owned(),
            Lang::Ru => "н/д".to_owned(),
        };
    };
    let a = v.abs();
    let s = if v.fract() == 0.0 && a < 1e15 {
        format!("{v:.0}")
    } else if !(1e-4..1e9).contains(&a) {
        format!("{v:.6e}")
    } else {
        let decimals = (6 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.decimals$}")
    };
    match lang {
        Lang::En => s,
        Lang::Ru => s.replace('.', ","),
    }
}

/// Row names of Table 1 in Excel's order: (English, Russian).
///
/// The Russian names are Excel's; the paper prints "Экцесс", a misspelling of "Эксцесс".
pub const TABLE1_ROWS: [(&str, &str); 14] = [
    ("Mean", "Среднее"),
    ("Standard Error", "Стандартная ошибка"),
    ("Median", "Медиана"),
    ("Mode", "Мода"),
    ("Standard Deviation", "Стандартное отклонение"),
    ("Sample Variance", "Дисперсия выборки"),
    ("Kurtosis", "Эксцесс"),
    ("Skewness", "Асимметричность"),
    ("Range", "Интервал"),
    ("Minimum", "Минимум"),
    ("Maximum", "Максимум"),
    ("Sum", "Сумма"),
    ("Count", "Счет"),
    ("Confidence Level(95.0%)", "Уровень надежности(95,0%)"),
];

fn table1_values(d: &Descriptive) -> [Option<f64>; 14] {
    [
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
    ]
}

fn render(header: &[String], rows: &[Vec<String>]) -> String {
    let ncol = header.len();
    let mut widths: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for row in rows {
        for (i, cell) in row.iter().enumerate().take(ncol) {
            widths[i] = widths[i].max(cell.chars().count());
        }
    }
    let mut out = String::new();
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
        let _ = writeln!(out, "{}", line.trim_end());
    }
    out
}

/// Table 1 for named series: one row per statistic, one column per series.
pub fn table1_text(series: &[(String, Descriptive)], lang: Lang) -> String {
    let mut header = vec![match lang {
        Lang::En => "Name".to_owned(),
        Lang::Ru => "Название".to_owned(),
    }];
    header.extend(series.iter().map(|(n, _)| n.clone()));
    let values: Vec<[Option<f64>; 14]> = series.iter().map(|(_, d)| table1_values(d)).collect();
    let rows: Vec<Vec<String>> = TABLE1_ROWS
        .iter()
        .enumerate()
        .map(|(i, (en, ru))| {
            let mut row = vec![match lang {
                Lang::En => (*en).to_owned(),
                Lang::Ru => (*ru).to_owned(),
            }];
            row.extend(values.iter().map(|v| number(v[i], lang)));
            row
        })
        .collect();
    render(&header, &rows)
}

/// Table 2 for y against x: Excel's regression statistics, ANOVA, coefficients and the
/// correlations. Russian names follow the paper (Multiple R is its "regression coefficient").
pub fn table2_text(x: &str, y: &str, r: &Regression, lang: Lang) -> String {
    let l = |en: &str, ru: &str| match lang {
        Lang::En => en.to_owned(),
        Lang::Ru => ru.to_owned(),
    };
    let n = |v: f64| number(Some(v), lang);
    let o = |v: Option<f64>| number(v, lang);
    let mut out = String::new();
    let _ = writeln!(out, "{}: y = {y}, x = {x}\n", l("Regression", "Регрессия"));
    let stats = vec![
        vec![
            l("Multiple R", "Коэффициент регрессии (множественный R)"),
            n(r.multiple_r),
        ],
        vec![l("R Square", "R-квадрат"), n(r.r_squared)],
        vec![
            l("Adjusted R Square", "Нормированный R-квадрат"),
            n(r.adjusted_r_squared),
        ],
        vec![
            l("Standard Error", "Стандартная ошибка"),
            n(r.standard_error),
        ],
        vec![l("Observations", "Наблюдения"), n(r.observations as f64)],
        vec![
            l("Pearson coefficient", "Коэффициент Пирсона"),
            n(r.pearson),
        ],
        vec![l("Pearson p-value", "P-значение Пирсона"), o(r.pearson_p)],
        vec![
            l("Spearman coefficient", "Коэффициент Спирмена"),
            n(r.spearman),
        ],
        vec![
            l("Spearman p-value", "P-значение Спирмена"),
            o(r.spearman_p),
        ],
    ];
    out.push_str(&render(
        &[l("Name", "Название"), l("Value", "Значение")],
        &stats,
    ));
    let _ = writeln!(out, "\n{}", l("ANOVA", "Дисперсионный анализ"));
    let ms_res = r.ss_residual / r.df_residual as f64;
    let anova = vec![
        vec![
            l("Regression", "Регрессия"),
            "1".to_owned(),
            n(r.ss_regression),
            n(r.ss_regression),
            o(r.f),
            o(r.significance_f),
        ],
        vec![
            l("Residual", "Остаток"),
            r.df_residual.to_string(),
            n(r.ss_residual),
            n(ms_res),
            String::new(),
            String::new(),
        ],
        vec![
            l("Total", "Итого"),
            (r.df_residual + 1).to_string(),
            n(r.ss_total),
            String::new(),
            String::new(),
            String::new(),
        ],
    ];
    out.push_str(&render(
        &[
            String::new(),
            "df".to_owned(),
            "SS".to_owned(),
            "MS".to_owned(),
            "F".to_owned(),
            l("Significance F", "Значимость F"),
        ],
        &anova,
    ));
    out.push('\n');
    let coef = vec![
        vec![
            l("Intercept", "Y-пересечение"),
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
    out.push_str(&render(
        &[
            String::new(),
            l("Coefficients", "Коэффициенты"),
            l("Standard Error", "Стандартная ошибка"),
            l("t Stat", "t-статистика"),
            l("P-value", "P-Значение"),
            l("Lower 95%", "Нижние 95%"),
            l("Upper 95%", "Верхние 95%"),
        ],
        &coef,
    ));
    out
}

/// The comparison of two series (without vs with accumulator) as name/value rows.
pub fn comparison_text(a: &str, b: &str, c: &Comparison, lang: Lang) -> String {
    let l = |en: &str, ru: &str| match lang {
        Lang::En => en.to_owned(),
        Lang::Ru => ru.to_owned(),
    };
    let n = |v: f64| number(Some(v), lang);
    let rows = vec![
        vec![format!("{} {a}", l("mean", "среднее")), n(c.mean_a)],
        vec![format!("{} {b}", l("mean", "среднее")), n(c.mean_b)],
        vec![
            l("ratio of means", "отношение средних"),
            n(c.ratio_of_means),
        ],
        vec![
            l(
                "ratio, 95 % interval (Fieller)",
                "отношение, 95 % интервал (Фиеллер)",
            ),
            format!(
                "{} .. {}",
                number(c.ratio_lower_95, lang),
                number(c.ratio_upper_95, lang)
            ),
        ],
        vec![l("Welch t", "t Уэлча"), n(c.welch_t)],
        vec![l("Welch df", "степени свободы Уэлча"), n(c.welch_df)],
        vec![l("Welch p-value", "P-значение Уэлча"), n(c.welch_p)],
        vec![
            l("one-way ANOVA F", "однофакторный дисперсионный анализ F"),
            n(c.anova_f),
        ],
        vec![
            l("ANOVA p-value", "P-значение дисперсионного анализа"),
            n(c.anova_p),
        ],
    ];
    render(&[l("Name", "Название"), l("Value", "Значение")], &rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_keep_seven_significant_digits_and_the_russian_comma() {
        assert_eq!(number(Some(17.933), Lang::En), "17.93300");
        assert_eq!(number(Some(0.0997616450837295), Lang::En), "0.09976165");
        assert_eq!(number(Some(-0.324001178), Lang::Ru), "-0,3240012");
        assert_eq!(number(Some(11.0), Lang::En), "11");
        assert_eq!(number(Some(3.0e-13), Lang::En), "3.000000e-13");
        assert_eq!(number(None, Lang::En), "n/a");
        assert_eq!(number(Some(f64::NAN), Lang::Ru), "н/д");
    }
}

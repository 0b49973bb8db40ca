//! Every number a user reads: a decimal point in English, a decimal comma in Russian (as in
//! the paper), for the report, the figures' ticks and labels, and the printed tables.
//!
//! The formats differ by where a number is shown, the separator never: each function
//! formats with Rust's `format!`, then one private function sets the separator.

use crate::Lang;
use crate::i18n::labels;

/// `s` (a number formatted with a point) with the separator of `lang`.
fn localise(lang: Lang, s: String) -> String {
    match lang {
        Lang::En => s,
        Lang::Ru => s.replace('.', ","),
    }
}

/// `value` with `decimals` digits after the separator; never `-0`.
pub fn fixed(lang: Lang, value: f64, decimals: usize) -> String {
    let s = format!("{value:.decimals$}");
    let s = if s == format!("-{:.decimals$}", 0.0) {
        format!("{:.decimals$}", 0.0)
    } else {
        s
    };
    localise(lang, s)
}

/// `v` with `digits` significant digits (at least the integer digits): the report's tables,
/// which print as many digits as the paper's. The rounding is
/// [`hydrobench_model::bench::significant`] (shared with the recorder's live page).
pub fn significant(lang: Lang, v: f64, digits: i32) -> String {
    localise(lang, hydrobench_model::bench::significant(v, digits))
}

/// A small probability in scientific notation with two decimals, e.g. `1.2E-06` (Excel's
/// style for Significance F).
pub fn scientific(lang: Lang, v: f64) -> String {
    localise(lang, format!("{v:.2E}"))
}

/// The printed tables' cells: 7 significant digits (enough to round to every precision the
/// paper prints), scientific below 1e-4 or from 1e9, whole numbers without decimals;
/// `n/a` (`н/д`) for None or a non-finite value, never NaN.
pub fn precise(lang: Lang, v: Option<f64>) -> String {
    let Some(v) = v.filter(|v| v.is_finite()) else {
        return labels(lang).not_available.to_owned();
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
    localise(lang, s)
}

/// An axis tick: as few decimals as the value needs (up to 3).
pub fn tick(lang: Lang, v: f64) -> String {
    let decimals = (0..=3)
        .find(|d| {
            let f = 10f64.powi(*d);
            ((v * f).round() - v * f).abs() < 1e-6 * f.max(1.0)
        })
        .unwrap_or(3) as usize;
    fixed(lang, v, decimals)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits_follow_the_paper() {
        // The paper prints 17,933 / 0,3092 / 1,0255 / 0,09976 (Table 1, "without").
        assert_eq!(significant(Lang::Ru, 17.93281818, 5), "17,933");
        assert_eq!(significant(Lang::Ru, 0.309207, 4), "0,3092");
        assert_eq!(significant(Lang::En, 1.025513, 5), "1.0255");
        assert_eq!(significant(Lang::En, 0.0997612, 4), "0.09976");
        assert_eq!(significant(Lang::En, 197.266, 6), "197.266");
    }

    #[test]
    fn numbers_keep_seven_significant_digits_and_the_russian_comma() {
        assert_eq!(precise(Lang::En, Some(17.933)), "17.93300");
        assert_eq!(precise(Lang::En, Some(0.0997616450837295)), "0.09976165");
        assert_eq!(precise(Lang::Ru, Some(-0.324001178)), "-0,3240012");
        assert_eq!(precise(Lang::En, Some(11.0)), "11");
        assert_eq!(precise(Lang::En, Some(3.0e-13)), "3.000000e-13");
        assert_eq!(precise(Lang::En, None), "n/a");
        assert_eq!(precise(Lang::Ru, Some(f64::NAN)), "н/д");
    }

    #[test]
    fn russian_ticks_use_decimal_comma() {
        assert_eq!(tick(Lang::Ru, 2.5), "2,5");
        assert_eq!(tick(Lang::En, 2.5), "2.5");
        assert_eq!(tick(Lang::En, 10.0), "10");
    }

    #[test]
    fn fixed_never_prints_minus_zero_and_scientific_localises() {
        assert_eq!(fixed(Lang::En, -0.0001, 2), "0.00");
        assert_eq!(fixed(Lang::Ru, 1.5, 1), "1,5");
        assert_eq!(scientific(Lang::Ru, 4.4e-7), "4,40E-7");
    }
}

//! Table 1 / Table 2 statistics against independent figures: the paper's printed tables and
//! scipy 1.17.1 (values pasted below with the code that produced them).

use hydrobench_cycles::Error;
use hydrobench_cycles::stats::{compare, descriptive, pearson, ranks, regression, spearman};

/// Parses the fixture copied from the shared reference (see tests/data/README.md).
fn table1_series() -> (Vec<f64>, Vec<f64>) {
    let text = include_str!("../../../tests/data/table1-peaks.csv");
    let mut without = Vec::new();
    let mut with = Vec::new();
    for line in text.lines().skip(1) {
        let cells: Vec<f64> = line
            .split(',')
            .map(|c| c.parse().expect("fixture is numeric"))
            .collect();
        without.push(cells[1]);
        with.push(cells[2]);
    }
    (without, with)
}

fn close(found: f64, expected: f64, tol: f64, what: &str) {
    assert!(
        (found - expected).abs() <= tol,
        "{what}: found {found}, expected {expected} (tolerance {tol})"
    );
}

/// Every value of the paper's Table 1 at its printed precision (decimal comma in the paper).
/// The "without" SD prints 1.0256, not the paper's 1.0255: sqrt(1.0518) = 1.02557 (docs/model.md).
#[test]
fn table1_reproduces_the_paper_at_printed_precision() -> Result<(), Error> {
    let (without, with) = table1_series();
    let w = descriptive(&without)?;
    let a = descriptive(&with)?;
    let f = |v: Option<f64>, p: usize| format!("{:.*}", p, v.expect("defined for n = 11"));
    assert_eq!(w.count, 11);
    assert_eq!(format!("{:.3}", w.mean), "17.933");
    assert_eq!(f(w.standard_error, 4), "0.3092");
    assert_eq!(format!("{:.1}", w.median), "17.5");
    assert_eq!(f(w.standard_deviation, 4), "1.0256");
    assert_eq!(f(w.sample_variance, 4), "1.0518");
    assert_eq!(f(w.kurtosis, 5), "0.09976");
    assert_eq!(f(w.skewness, 5), "0.96401");
    assert_eq!(a.count, 11);
    assert_eq!(format!("{:.3}", a.mean), "10.460");
    assert_eq!(f(a.standard_error, 4), "0.3199");
    assert_eq!(format!("{:.3}", a.median), "10.235");
    assert_eq!(f(a.standard_deviation, 3), "1.061");
    assert_eq!(f(a.sample_variance, 4), "1.1259");
    assert_eq!(f(a.kurtosis, 4), "-0.3240");
    assert_eq!(f(a.skewness, 4), "0.5128");
    Ok(())
}

/// scipy 1.17.1, `.venv/bin/python`:
/// ```text
/// import numpy as np, scipy.stats as st
/// x = np.array(without)   # then with
/// x.mean(), x.std(ddof=1), x.var(ddof=1), st.skew(x, bias=False),
/// st.kurtosis(x, bias=False), st.sem(x), st.t.ppf(0.975, n-1) * st.sem(x)
/// without: 17.933 1.02559475427676 1.0518446 0.964012932617837 0.0997616450837295
///          0.309228453353886 0.689003931057418
/// with: 10.4603636363636 1.06106090991302 1.12585025454545 0.512765098784917
///       -0.324001178208416 0.319921901626781 0.712830418615962
/// ```
#[test]
fn descriptive_matches_scipy() -> Result<(), Error> {
    let (without, with) = table1_series();
    let cases = [
        (
            &without,
            [
                17.933,
                1.02559475427676,
                1.0518446,
                0.964012932617837,
                0.0997616450837295,
                0.309228453353886,
                0.689003931057418,
            ],
        ),
        (
            &with,
            [
                10.4603636363636,
                1.06106090991302,
                1.12585025454545,
                0.512765098784917,
                -0.324001178208416,
                0.319921901626781,
                0.712830418615962,
            ],
        ),
    ];
    for (x, e) in cases {
        let d = descriptive(x)?;
        let tol = 1e-12;
        close(d.mean, e[0], tol, "mean");
        close(d.standard_deviation.expect("n>1"), e[1], tol, "sd");
        close(d.sample_variance.expect("n>1"), e[2], tol, "variance");
        close(d.skewness.expect("n>2"), e[3], tol, "skewness");
        close(d.kurtosis.expect("n>3"), e[4], tol, "kurtosis");
        close(d.standard_error.expect("n>1"), e[5], tol, "se");
        close(d.confidence_level_95.expect("n>1"), e[6], 1e-9, "ci");
    }
    // Range, min, max, sum by hand: without 20.013 - 16.773 = 3.24, sum = 11 * 17.933.
    let d = descriptive(&without)?;
    close(d.range, 3.24, 1e-12, "range");
    close(d.minimum, 16.773, 0.0, "min");
    close(d.maximum, 20.013, 0.0, "max");
    close(d.sum, 197.263, 1e-9, "sum");
    assert_eq!(d.mode, None, "no value repeats");
    Ok(())
}

/// scipy: `st.skew([2,4,4,5], bias=False)` = -1.1293381149712478,
/// `st.kurtosis([2,4,4,5], bias=False)` = 2.2271468144044313. Excel MODE = 4.
#[test]
fn descriptive_of_four_values_with_a_mode() -> Result<(), Error> {
    let d = descriptive(&[2.0, 4.0, 4.0, 5.0])?;
    close(
        d.skewness.expect("n = 4"),
        -1.1293381149712478,
        1e-12,
        "skew",
    );
    close(
        d.kurtosis.expect("n = 4"),
        2.2271468144044313,
        1e-12,
        "kurt",
    );
    assert_eq!(d.mode, Some(4.0));
    close(d.median, 4.0, 0.0, "median");
    Ok(())
}

/// Excel MODE returns the first value in data order among equally frequent ones.
#[test]
fn mode_tie_takes_the_first_in_data_order() -> Result<(), Error> {
    assert_eq!(descriptive(&[3.0, 1.0, 1.0, 3.0, 2.0])?.mode, Some(3.0));
    assert_eq!(descriptive(&[3.0, 1.0, 1.0, 3.0, 1.0])?.mode, Some(1.0));
    Ok(())
}

/// Too few values: the undefined statistics are None (Excel's #DIV/0!), never NaN.
#[test]
fn small_n_gives_none_not_nan() -> Result<(), Error> {
    let one = descriptive(&[5.0])?;
    assert_eq!(one.count, 1);
    assert_eq!(one.mean, 5.0);
    assert_eq!(one.standard_deviation, None);
    assert_eq!(one.standard_error, None);
    assert_eq!(one.confidence_level_95, None);
    assert_eq!(one.skewness, None);
    assert_eq!(one.kurtosis, None);
    let three = descriptive(&[1.0, 2.0, 4.0])?;
    assert!(three.skewness.is_some());
    assert_eq!(three.kurtosis, None, "KURT needs n >= 4");
    let constant = descriptive(&[2.0, 2.0, 2.0, 2.0])?;
    assert_eq!(constant.standard_deviation, Some(0.0));
    assert_eq!(
        constant.skewness, None,
        "SKEW of a constant series is #DIV/0!"
    );
    assert_eq!(constant.kurtosis, None);
    assert!(matches!(
        descriptive(&[]),
        Err(Error::TooFew {
            needed: 1,
            found: 0,
            ..
        })
    ));
    assert!(matches!(
        descriptive(&[1.0, f64::NAN]),
        Err(Error::Undefined { .. })
    ));
    Ok(())
}

/// scipy 1.17.1: `st.linregress(without, with)` ->
/// slope 0.9742154877250876, intercept -7.010242705010356, rvalue 0.9416521562630394,
/// pvalue 1.5060610838305328e-05, stderr 0.11607572098826795,
/// intercept_stderr 2.084678298818354; `st.spearmanr(without, with)` -> 1.0 (both sorted).
#[test]
fn regression_matches_scipy_linregress() -> Result<(), Error> {
    let (without, with) = table1_series();
    let r = regression(&without, &with)?;
    close(r.slope, 0.9742154877250876, 1e-12, "slope");
    close(r.intercept, -7.010242705010356, 1e-10, "intercept");
    close(r.multiple_r, 0.9416521562630394, 1e-12, "multiple r");
    close(r.pearson, 0.9416521562630394, 1e-12, "pearson");
    close(r.r_squared, 0.9416521562630394_f64.powi(2), 1e-12, "r2");
    close(
        r.slope_standard_error,
        0.11607572098826795,
        1e-12,
        "slope se",
    );
    close(
        r.intercept_standard_error,
        2.084678298818354,
        1e-10,
        "intercept se",
    );
    close(
        r.slope_p.expect("imperfect fit"),
        1.5060610838305328e-05,
        1e-15,
        "slope p",
    );
    // Simple regression: significance F equals the slope's p and F = t^2.
    close(
        r.significance_f.expect("imperfect fit"),
        1.5060610838305328e-05,
        1e-15,
        "sig F",
    );
    let t = 0.9742154877250876 / 0.11607572098826795;
    close(r.f.expect("imperfect fit"), t * t, 1e-8, "F");
    close(
        r.pearson_p.expect("|r| < 1"),
        1.5060610838305454e-05,
        1e-15,
        "pearson p",
    );
    assert_eq!(r.observations, 11);
    assert_eq!(r.df_residual, 9);
    close(r.spearman, 1.0, 1e-15, "spearman");
    assert_eq!(r.spearman_p, None, "rho = 1 has no t statistic");
    // Adjusted R^2 by hand: 1 - (1 - R^2) * 10 / 9.
    let r2 = 0.9416521562630394_f64.powi(2);
    close(
        r.adjusted_r_squared,
        1.0 - (1.0 - r2) * 10.0 / 9.0,
        1e-12,
        "adj r2",
    );
    Ok(())
}

/// Small n = 3. scipy: `st.linregress([1,2,4], [1.5,1.9,4.4])` -> slope 1.0071428571428571,
/// intercept 0.25, rvalue 0.978883465889473, pvalue 0.13106105173871782,
/// stderr 0.21032045520479278, intercept_stderr 0.5564556201017821.
#[test]
fn regression_with_three_points_matches_scipy() -> Result<(), Error> {
    let r = regression(&[1.0, 2.0, 4.0], &[1.5, 1.9, 4.4])?;
    close(r.slope, 1.0071428571428571, 1e-12, "slope");
    close(r.intercept, 0.25, 1e-12, "intercept");
    close(r.multiple_r, 0.978883465889473, 1e-12, "r");
    close(
        r.slope_p.expect("imperfect"),
        0.13106105173871782,
        1e-12,
        "p",
    );
    close(
        r.slope_standard_error,
        0.21032045520479278,
        1e-12,
        "slope se",
    );
    close(
        r.intercept_standard_error,
        0.5564556201017821,
        1e-12,
        "intercept se",
    );
    assert!(matches!(
        regression(&[1.0, 2.0], &[1.0, 3.0]),
        Err(Error::TooFew {
            needed: 3,
            found: 2,
            ..
        })
    ));
    assert!(matches!(
        regression(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]),
        Err(Error::Undefined { .. })
    ));
    assert!(matches!(
        regression(&[1.0, 2.0, 3.0], &[1.0, 2.0]),
        Err(Error::Length { .. })
    ));
    Ok(())
}

/// A perfect fit: F and t are undefined (Excel #NUM!), reported as None, not NaN or inf.
#[test]
fn perfect_fit_has_no_f() -> Result<(), Error> {
    let r = regression(&[1.0, 2.0, 3.0, 4.0], &[3.0, 5.0, 7.0, 9.0])?;
    close(r.slope, 2.0, 1e-12, "slope");
    close(r.intercept, 1.0, 1e-12, "intercept");
    assert_eq!(r.f, None);
    assert_eq!(r.significance_f, None);
    assert_eq!(r.slope_t, None);
    assert_eq!(r.pearson_p, None);
    Ok(())
}

/// Ties. scipy: `st.spearmanr([1,2,2,3,4,4,4,5], [2,1,3,3,5,4,6,6])` ->
/// statistic 0.9007775105401477, pvalue 0.0022640090646742616;
/// `st.pearsonr(...)` -> 0.8767227853705734, pvalue 0.00426132570253361;
/// `st.rankdata([1,2,2,3,4,4,4,5])` -> [1, 2.5, 2.5, 4, 6, 6, 6, 8].
#[test]
fn spearman_with_ties_matches_scipy() -> Result<(), Error> {
    let x = [1.0, 2.0, 2.0, 3.0, 4.0, 4.0, 4.0, 5.0];
    let y = [2.0, 1.0, 3.0, 3.0, 5.0, 4.0, 6.0, 6.0];
    assert_eq!(ranks(&x), [1.0, 2.5, 2.5, 4.0, 6.0, 6.0, 6.0, 8.0]);
    let (rho, p) = spearman(&x, &y)?;
    close(rho, 0.9007775105401477, 1e-12, "rho");
    close(p.expect("|rho| < 1"), 0.0022640090646742616, 1e-12, "rho p");
    let (r, p) = pearson(&x, &y)?;
    close(r, 0.8767227853705734, 1e-12, "r");
    close(p.expect("|r| < 1"), 0.00426132570253361, 1e-12, "r p");
    assert!(matches!(
        spearman(&[1.0, 2.0], &[2.0, 1.0]),
        Err(Error::TooFew { .. })
    ));
    Ok(())
}

/// scipy: `st.ttest_ind(without, with, equal_var=False)` -> statistic 16.79467789991477,
/// pvalue 3.005997182086146e-13, df 19.976929102664858; `st.f_oneway(without, with)` ->
/// 282.0612057618849, pvalue 2.9433042033994873e-13.
/// Unequal sizes: a = [1.2,2.5,3.1,4.8,5.0], b = [2.0,4.1,6.3,9.2]: Welch t
/// -1.2242921843048287, p 0.2838964075311759, df 4.282146513071117; f_oneway
/// 1.7377493171750555, p 0.22891982546799142.
#[test]
fn comparison_matches_scipy_welch_and_anova() -> Result<(), Error> {
    let (without, with) = table1_series();
    let c = compare(&without, &with)?;
    close(c.welch_t, 16.79467789991477, 1e-10, "welch t");
    close(c.welch_df, 19.976929102664858, 1e-10, "welch df");
    close(c.welch_p, 3.005997182086146e-13, 1e-18, "welch p");
    close(c.anova_f, 282.0612057618849, 1e-8, "anova f");
    close(c.anova_p, 2.9433042033994873e-13, 1e-18, "anova p");
    close(c.ratio_of_means, 17.933 / 10.4603636363636, 1e-12, "ratio");
    let c = compare(&[1.2, 2.5, 3.1, 4.8, 5.0], &[2.0, 4.1, 6.3, 9.2])?;
    close(c.welch_t, -1.2242921843048287, 1e-12, "welch t");
    close(c.welch_df, 4.282146513071117, 1e-10, "welch df");
    close(c.welch_p, 0.2838964075311759, 1e-10, "welch p");
    close(c.anova_f, 1.7377493171750555, 1e-10, "anova f");
    close(c.anova_p, 0.22891982546799142, 1e-10, "anova p");
    assert!(matches!(
        compare(&[1.0], &[1.0, 2.0]),
        Err(Error::TooFew { .. })
    ));
    Ok(())
}

/// Fieller's bounds R solve (m_a - R m_b)^2 = t^2 (se_a^2 + R^2 se_b^2) with
/// t = t(0.975, df_welch) (checked here by substitution, independent of the quadratic).
#[test]
fn fieller_bounds_satisfy_their_defining_equation() -> Result<(), Error> {
    let (without, with) = table1_series();
    let c = compare(&without, &with)?;
    let (dw, da) = (descriptive(&without)?, descriptive(&with)?);
    let (sa, sb) = (
        dw.standard_error.expect("n>1"),
        da.standard_error.expect("n>1"),
    );
    let t = statrs::distribution::ContinuousCDF::inverse_cdf(
        &statrs::distribution::StudentsT::new(0.0, 1.0, c.welch_df).expect("df > 0"),
        0.975,
    );
    let lo = c.ratio_lower_95.expect("bounded");
    let hi = c.ratio_upper_95.expect("bounded");
    assert!(lo < c.ratio_of_means && c.ratio_of_means < hi, "{lo} {hi}");
    for r in [lo, hi] {
        let lhs = (dw.mean - r * da.mean).powi(2);
        let rhs = t * t * (sa * sa + r * r * sb * sb);
        close(lhs, rhs, 1e-9, "Fieller equation");
    }
    Ok(())
}

//! Fixtures built in code: a synthetic bench run and the report inputs of Table 1.
#![allow(dead_code)]

use hydrobench_reports::{
    CycleEnergy, DescriptiveStats, Peak, Phase, PhaseKind, ResidualPhase, ResidualRow, SweepPoint,
};

/// The 11 + 11 peaks of `tests/data/table1-peaks.csv` [MPa]: (without, with).
pub fn table1_peaks() -> (Vec<f64>, Vec<f64>) {
    let text = include_str!("../../../tests/data/table1-peaks.csv");
    let mut without = Vec::new();
    let mut with = Vec::new();
    for line in text.lines().skip(1) {
        let f: Vec<f64> = line
            .split(',')
            .skip(1)
            .map(|v| v.parse().expect("fixture number"))
            .collect();
        without.push(f[0]);
        with.push(f[1]);
    }
    (without, with)
}

/// Table 1 of those peaks. Values from Python's statistics and scipy (not from this crate):
/// `statistics.mean/stdev/variance/median`, `scipy.stats.skew(v, bias=False)`,
/// `scipy.stats.kurtosis(v, bias=False)`, `scipy.stats.t.ppf(0.975, 10) * s / sqrt(11)`.
pub fn table1() -> hydrobench_reports::Table1 {
    hydrobench_reports::Table1 {
        without: DescriptiveStats {
            mean: 17.933,
            standard_error: Some(0.30922845335388593),
            median: 17.5,
            mode: None,
            standard_deviation: Some(1.0255947542767565),
            sample_variance: Some(1.0518446000000006),
            kurtosis: Some(0.09976164508372953),
            skewness: Some(0.9640129326178367),
            range: 3.240000000000002,
            minimum: 16.773,
            maximum: 20.013,
            sum: 197.263,
            count: 11,
            confidence_level_95: Some(0.6890039310574185),
        },
        with: DescriptiveStats {
            mean: 10.460363636363637,
            standard_error: Some(0.3199219016267812),
            median: 10.235,
            mode: None,
            standard_deviation: Some(1.061060909913024),
            sample_variance: Some(1.1258502545454543),
            kurtosis: Some(-0.32400117820841556),
            skewness: Some(0.5127650987849167),
            range: 3.4989999999999988,
            minimum: 8.742,
            maximum: 12.241,
            sum: 115.06400000000001,
            count: 11,
            confidence_level_95: Some(0.7128304186159619),
        },
    }
}

/// A synthetic run of `peaks.len()` cycles of 6 s (lift 0-2 s, hold 2-3 s, lower 3-5 s,
/// hold 5-6 s) sampled at 100 Hz: the piston-side pressure jumps to each cycle's peak at
/// the start of the lift and rings down (3 Hz, decay time 0.3 s) to 9 MPa; the accumulator
/// charges while lowering and discharges during the lift.
pub struct Run {
    pub t_s: Vec<f64>,
    pub p_piston_mpa: Vec<f64>,
    pub p_accumulator_mpa: Vec<f64>,
    pub phases: Vec<Phase>,
    pub peaks: Vec<Peak>,
}

pub fn run(peaks: &[f64]) -> Run {
    let dt = 0.01;
    let n = (peaks.len() as f64 * 6.0 / dt) as usize;
    let mut r = Run {
        t_s: Vec::with_capacity(n),
        p_piston_mpa: Vec::with_capacity(n),
        p_accumulator_mpa: Vec::with_capacity(n),
        phases: Vec::new(),
        peaks: Vec::new(),
    };
    for (c, peak) in peaks.iter().enumerate() {
        let t0 = c as f64 * 6.0;
        for (a, b, kind) in [
            (0.0, 2.0, PhaseKind::Lift),
            (2.0, 3.0, PhaseKind::Hold),
            (3.0, 5.0, PhaseKind::Lower),
            (5.0, 6.0, PhaseKind::Hold),
        ] {
            r.phases.push(Phase {
                t_start_s: t0 + a,
                t_end_s: t0 + b,
                kind,
            });
        }
        r.peaks.push(Peak {
            t_s: t0 + 0.1,
            p_mpa: *peak,
        });
    }
    for i in 0..n {
        let t = i as f64 * dt;
        let c = ((t / 6.0) as usize).min(peaks.len() - 1);
        let tc = t - c as f64 * 6.0;
        let p = if tc < 2.0 {
            // rises to the peak at 0.1 s, then rings down around 9 MPa
            if tc < 0.1 {
                2.0 + (peaks[c] - 2.0) * tc / 0.1
            } else {
                let s = tc - 0.1;
                9.0 + (peaks[c] - 9.0)
                    * (-s / 0.3).exp()
                    * (2.0 * std::f64::consts::PI * 3.0 * s).cos()
            }
        } else if tc < 3.0 {
            8.0
        } else if tc < 5.0 {
            4.0
        } else {
            2.0
        };
        let acc = if tc < 2.0 {
            9.0 - 2.0 * tc / 2.0
        } else if tc < 3.0 {
            7.0
        } else if tc < 5.0 {
            7.0 + (tc - 3.0)
        } else {
            9.0
        };
        r.t_s.push(t);
        r.p_piston_mpa.push(p);
        r.p_accumulator_mpa.push(acc);
    }
    r
}

/// 11 cycles: lift work 60 kJ + 0.5 kJ per cycle, stored 22 kJ, returned 18 kJ (30 %), of
/// which 15 kJ delivered into the line (the throttle took 3 kJ).
pub fn energy() -> Vec<CycleEnergy> {
    (1..=11)
        .map(|c| CycleEnergy {
            cycle: c,
            lift_j: 60_000.0 + 500.0 * c as f64,
            stored_j: 22_000.0,
            returned_j: 18_000.0 + 100.0 * (c % 3) as f64,
            delivered_j: 15_000.0 + 100.0 * (c % 3) as f64,
        })
        .collect()
}

/// A 3 x 5 sweep: V0 4..12 L, P0 5, 6.5, 8 MPa.
pub fn sweep() -> Vec<SweepPoint> {
    let mut v = Vec::new();
    for p0 in [5.0, 6.5, 8.0] {
        for v0 in [4.0, 6.0, 8.0, 10.0, 12.0] {
            v.push(SweepPoint {
                v0_l: v0,
                p0_mpa: p0,
                peak_mpa: 11.0 + 14.0 / v0 + 0.3 * p0,
                recovered_j: 1000.0 * (12.0 + 0.6 * v0 - 0.04 * v0 * v0 + 0.8 * p0),
            });
        }
    }
    v
}

/// A model curve for Fig. 3 / Fig. 4 shaped like the paper's (eq. 3 with l = 1.2 m,
/// b1 = 0.4 m, gamma = 0.35 rad): sin beta over phi in [-0.6, 1.2] rad, and phi(t) rising
/// slowly then faster.
pub fn geometry() -> (Vec<f64>, Vec<f64>) {
    let (l, b1, gamma) = (1.2f64, 0.4f64, 0.35f64);
    let phi: Vec<f64> = (0..=180).map(|i| -0.6 + 1.8 * i as f64 / 180.0).collect();
    let sb = phi
        .iter()
        .map(|p| {
            let s = (l * l + b1 * b1 - 2.0 * l * b1 * (gamma + p).cos()).sqrt();
            b1 * (gamma + p).sin() / s
        })
        .collect();
    (phi, sb)
}

/// Table 2 at the paper's level (Multiple R 0.974, R² 0.948, Spearman 0.9736), with the
/// line that `model_peaks` of [`draw_sample_figures`] were made from (0.95 x + 0.7, plus a
/// wiggle): the figure draws the line it is given. The rest of Excel's output is consistent
/// with those at n = 11 (SS total 10: SS regression 9.48, residual 0.52 on 9 df, F 164.1);
/// the coefficients' errors and p-values are placeholders of that size.
pub fn table2() -> hydrobench_reports::Table2 {
    hydrobench_reports::Table2 {
        multiple_r: 0.974,
        r_squared: 0.948,
        adjusted_r_squared: 0.9422,
        standard_error: 0.2404,
        observations: 11,
        ss_regression: 9.48,
        ss_residual: 0.52,
        ss_total: 10.0,
        df_residual: 9,
        f: Some(164.1),
        significance_f: Some(4.4e-7),
        intercept: 0.7,
        intercept_standard_error: 0.8,
        intercept_t: Some(0.875),
        intercept_p: Some(0.40),
        intercept_lower_95: -1.11,
        intercept_upper_95: 2.51,
        slope: 0.95,
        slope_standard_error: 0.0742,
        slope_t: Some(12.8),
        slope_p: Some(4.4e-7),
        slope_lower_95: 0.782,
        slope_upper_95: 1.118,
        pearson: 0.974,
        pearson_p: Some(4.4e-7),
        spearman: 0.9736,
        spearman_p: Some(4.6e-7),
    }
}

/// The note a hostile (or careless) operator typed: must show as text, never run.
pub const HOSTILE_NOTE: &str =
    "<script>alert(1)</script><img src=x onerror=\"document.title='pwned'\">";

/// A complete report in `lang`: every figure, both tables, energy, flags, a hostile note in
/// the metadata and a hashed input file (`input`, written by the caller).
pub fn sample_report(
    lang: hydrobench_reports::Lang,
    input: &std::path::Path,
) -> hydrobench_reports::Report {
    use hydrobench_reports::{CycleRow, Flag, InputFile, Report, RunMeta, SealWear, Software};
    let (pw, pa) = table1_peaks();
    let mut software = Software::new("hydrobench", "0.1.0");
    let mut cycles = Vec::new();
    for (series, run_name, peaks) in [("without", "without.mcap", &pw), ("with", "with.mcap", &pa)]
    {
        for (i, p) in peaks.iter().enumerate() {
            cycles.push(CycleRow {
                series: series.into(),
                run: run_name.into(),
                cycle: i as u32 + 1,
                peak_mpa: *p,
            });
        }
    }
    software
        .details
        .push(("command".into(), "hydrobench report <fixture>".into()));
    Report {
        lang,
        title: String::new(),
        generated: "2026-01-01T00:00:00Z".into(),
        software: Some(software),
        inputs: vec![
            InputFile::hash(input).expect("hash fixture"),
            InputFile::from_bytes("params (in memory)", b"abc"),
        ],
        units: Default::default(),
        runs: vec![
            RunMeta {
                name: "without.mcap".into(),
                series: "without".into(),
                cycles: 11,
                metadata: vec![
                    ("operator".into(), "Иванов & <b>Petrov</b>".into()),
                    ("notes".into(), HOSTILE_NOTE.into()),
                    ("<key>".into(), "value \"quoted\" 'single'".into()),
                ],
            },
            RunMeta {
                name: "with.mcap".into(),
                series: "with".into(),
                cycles: 11,
                metadata: vec![],
            },
        ],
        table1: Some(table1()),
        table2: Some(table2()),
        // Residuals by phase: 0.5^2 * 900 + 1.0^2 * 100 = 325 MPa^2 of squared residual, the
        // lift's 225 of it (69.2 %).
        residuals: vec![
            ResidualRow {
                phase: ResidualPhase::Lift,
                samples: 900,
                rms_mpa: 0.5,
                mean_mpa: -0.1,
                share: 225.0 / 325.0,
            },
            ResidualRow {
                phase: ResidualPhase::Ringing,
                samples: 100,
                rms_mpa: 1.0,
                mean_mpa: 0.2,
                share: 100.0 / 325.0,
            },
        ],
        peak_ratio: Some(17.933 / 10.460363636363637),
        accumulator_energy_share: Some(0.3),
        cycles,
        energy: energy(),
        // As the analysis decides at the paper's limit 0.533: 0.61 in order, 0.52 worn.
        flags: vec![
            Flag::seal_wear(
                SealWear {
                    log_decrement: 0.61,
                    worn: false,
                    limit: 0.533,
                },
                lang,
            ),
            Flag::seal_wear(
                SealWear {
                    log_decrement: 0.52,
                    worn: true,
                    limit: 0.533,
                },
                lang,
            ),
            Flag::relief_valve(20.013, 22.0, lang),
        ],
        seal_wear_limit: Some(0.533),
        design: None,
        condition: vec![hydrobench_reports::ConditionRow {
            run: "with.mcap".into(),
            accumulator: true,
            quantity: "P0".into(),
            estimate: Some(5.15e6),
            se: Some(1e4),
            nominal: Some(8e6),
            unit: "Pa".into(),
            verdict: "ALARM".into(),
            rule: "OK within 10 % of nominal, WARN within 20 %, ALARM beyond".into(),
            evidence: "fit: 5.15 +- 0.01 MPa, nominal 8.00 MPa: -35.6 % <b>".into(),
            action: "recharge".into(),
        }],
        figures: sample_figures(lang),
    }
}

/// The figures of [`sample_report`], drawn once per language and test binary.
pub fn sample_figures(lang: hydrobench_reports::Lang) -> Vec<hydrobench_reports::Figure> {
    use std::sync::OnceLock;
    static EN: OnceLock<Vec<hydrobench_reports::Figure>> = OnceLock::new();
    static RU: OnceLock<Vec<hydrobench_reports::Figure>> = OnceLock::new();
    let cell = match lang {
        hydrobench_reports::Lang::En => &EN,
        hydrobench_reports::Lang::Ru => &RU,
    };
    cell.get_or_init(|| draw_sample_figures(lang)).clone()
}

fn draw_sample_figures(lang: hydrobench_reports::Lang) -> Vec<hydrobench_reports::Figure> {
    use hydrobench_reports::{Figure, RunPlot, figures};
    let (pw, pa) = table1_peaks();
    let run_without = run(&pw);
    let run_with = run(&pa);
    let (phi, sb) = geometry();
    let model_peaks: Vec<f64> = pw
        .iter()
        .map(|p| 0.95 * p + 0.7 + 0.2 * (p * 7.0).sin())
        .collect();
    let plot = |name, r: &'_ Run| {
        figures::run_pressures(
            &RunPlot {
                name,
                t_s: &r.t_s,
                p_piston_mpa: &r.p_piston_mpa,
                p_accumulator_mpa: Some(&r.p_accumulator_mpa),
                phases: &r.phases,
                peaks: &r.peaks,
            },
            lang,
        )
        .expect("run figure")
    };
    let fig = |caption: &str, png: Vec<u8>| Figure {
        caption: caption.to_owned(),
        png,
    };
    vec![
        fig(
            "Fig. 3",
            figures::sin_beta_vs_phi(&phi, &sb, lang).expect("fig3"),
        ),
        fig("without.mcap", plot("without.mcap", &run_without)),
        fig("with.mcap", plot("with.mcap", &run_with)),
        fig(
            "Table 1",
            figures::peak_boxplots(&pw, &pa, lang).expect("box"),
        ),
        fig(
            "energy",
            figures::energy_per_cycle(&energy(), lang).expect("energy"),
        ),
        fig(
            "Table 2",
            figures::regression_scatter(&pw, &model_peaks, &table2(), lang).expect("scatter"),
        ),
        fig(
            "sweep",
            figures::design_sweep(&sweep(), lang).expect("sweep"),
        ),
        fig(
            HOSTILE_NOTE,
            figures::phi_vs_time(&phi, &sb, lang).expect("fig4"),
        ),
    ]
}

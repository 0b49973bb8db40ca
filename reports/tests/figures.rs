//! Every figure in both languages: a valid PNG of the documented size with ink on it.
//! The PNGs are also written to `$CARGO_TARGET_TMPDIR/figures/` for looking at.

mod common;

use hydrobench_reports::{Error, Lang, RunPlot, Xy, figures};

/// Decodes `png` and returns (width, height, share of pixels that are not white).
fn inspect(png_bytes: &[u8]) -> (u32, u32, f64) {
    let decoder = png::Decoder::new(std::io::Cursor::new(png_bytes));
    let mut reader = decoder.read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size().expect("buffer size")];
    let info = reader.next_frame(&mut buf).expect("PNG frame");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let px = &buf[..info.buffer_size()];
    let ink = px.chunks(3).filter(|p| p != &[255, 255, 255]).count();
    (info.width, info.height, ink as f64 / (px.len() / 3) as f64)
}

fn save(name: &str, lang: Lang, png: &[u8]) {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("figures");
    std::fs::create_dir_all(&dir).expect("figure dir");
    std::fs::write(dir.join(format!("{name}-{lang}.png")), png).expect("write figure");
}

/// All figures for `lang`, with their names.
fn all_figures(lang: Lang) -> Vec<(&'static str, Vec<u8>)> {
    let (phi, sin_beta) = common::geometry();
    let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.005).collect();
    let phi_t: Vec<f64> = t.iter().map(|t| -0.5 + 0.15 * t + 0.3 * t * t).collect();
    let ring = |amp: f64, t: f64| {
        if t < 0.1 {
            9.0 + amp * t / 0.1
        } else {
            11.0 + (amp - 2.0)
                * (-(t - 0.1) / 0.25).exp()
                * (2.0 * std::f64::consts::PI * 3.0 * (t - 0.1)).cos()
        }
    };
    let without: Vec<f64> = t.iter().map(|t| ring(9.0, *t)).collect();
    let with: Vec<f64> = t.iter().map(|t| ring(4.5, *t)).collect();
    let acc: Vec<f64> = t.iter().map(|t| 12.0 - 2.0 * t).collect();
    let (pw, pa) = common::table1_peaks();
    let run = common::run(&pw);
    let model_peaks: Vec<f64> = pw
        .iter()
        .map(|p| 0.95 * p + 0.7 + 0.2 * (p * 7.0).sin())
        .collect();
    let model_p: Vec<f64> = run.p_piston_mpa.iter().map(|p| 0.97 * p + 0.2).collect();
    let plot = RunPlot {
        name: "without-accumulator.mcap",
        t_s: &run.t_s,
        p_piston_mpa: &run.p_piston_mpa,
        p_accumulator_mpa: Some(&run.p_accumulator_mpa),
        phases: &run.phases,
        peaks: &run.peaks,
    };
    let n = 1200; // the first two cycles
    vec![
        (
            "fig3-sin-beta",
            figures::sin_beta_vs_phi(&phi, &sin_beta, lang).expect("fig3"),
        ),
        (
            "fig4-phi",
            figures::phi_vs_time(&t, &phi_t, lang).expect("fig4"),
        ),
        (
            "fig5-pressure",
            figures::pressure_with_without(
                Xy::new(&t, &without),
                Xy::new(&t, &with),
                Some(Xy::new(&t, &acc)),
                lang,
            )
            .expect("fig5"),
        ),
        (
            "run-pressures",
            figures::run_pressures(&plot, lang).expect("run"),
        ),
        (
            "peak-boxplots",
            figures::peak_boxplots(&pw, &pa, lang).expect("box"),
        ),
        (
            "energy",
            figures::energy_per_cycle(&common::energy(), lang).expect("energy"),
        ),
        (
            "model-vs-experiment",
            figures::model_vs_experiment(
                Xy::new(&run.t_s[..n], &model_p[..n]),
                Xy::new(&run.t_s[..n], &run.p_piston_mpa[..n]),
                lang,
            )
            .expect("mve"),
        ),
        (
            "regression",
            figures::regression_scatter(&pw, &model_peaks, &common::table2(), lang)
                .expect("scatter"),
        ),
        (
            "design-sweep",
            figures::design_sweep(&common::sweep(), lang).expect("sweep"),
        ),
    ]
}

#[test]
fn every_figure_is_a_png_of_the_documented_size_with_ink() {
    for lang in [Lang::En, Lang::Ru] {
        for (name, png) in all_figures(lang) {
            save(name, lang, &png);
            let (w, h, ink) = inspect(&png);
            let expected = if name == "design-sweep" {
                (1600, 720)
            } else {
                (1200, 720)
            };
            assert_eq!((w, h), expected, "{name} {lang}");
            // Axes, labels and data: more than 2 % of pixels, but a white background
            // (the run figure's phase shading covers the plot area).
            let max = if name == "run-pressures" { 0.9 } else { 0.6 };
            assert!(ink > 0.02 && ink < max, "{name} {lang}: ink share {ink}");
        }
    }
}

#[test]
fn russian_and_english_figures_differ() {
    let en = all_figures(Lang::En);
    let ru = all_figures(Lang::Ru);
    for ((name, a), (_, b)) in en.iter().zip(&ru) {
        assert_ne!(a, b, "{name}: labels did not change with the language");
    }
}

#[test]
fn mismatched_lengths_are_reported_with_both_lengths() {
    let err = figures::phi_vs_time(&[0.0, 1.0, 2.0], &[0.0, 1.0], Lang::En).expect_err("must fail");
    assert!(matches!(err, Error::Input { .. }), "{err}");
    let msg = err.to_string();
    assert!(msg.contains('3') && msg.contains('2'), "{msg}");
}

#[test]
fn all_nan_trace_is_an_error_not_an_empty_chart() {
    let t = [0.0, 1.0];
    let p = [f64::NAN, f64::NAN];
    let err = figures::model_vs_experiment(Xy::new(&t, &p), Xy::new(&t, &p), Lang::Ru)
        .expect_err("must fail");
    assert!(err.to_string().contains("no finite point"), "{err}");
}

#[test]
fn trace_column_missing_is_named() {
    let trace = hydrobench_model::trace::Trace::new(vec![0.0, 0.1]);
    let err = Xy::from_trace(&trace, hydrobench_model::trace::P_PISTON_MPA).expect_err("must fail");
    assert!(err.to_string().contains("p_piston_mpa"), "{err}");
}

#[test]
fn run_plot_from_a_trace_uses_the_schema_columns() {
    use hydrobench_model::trace::{P_ACCUMULATOR_MPA, P_PISTON_MPA, Trace};
    let mut trace = Trace::new(vec![0.0, 0.5, 1.0]);
    trace.set_column(P_PISTON_MPA, vec![10.0, 18.0, 12.0]);
    let plot = RunPlot::from_trace("a.mcap", &trace, &[], &[]).expect("piston column present");
    assert_eq!(plot.p_piston_mpa, &[10.0, 18.0, 12.0]);
    assert!(plot.p_accumulator_mpa.is_none());
    trace.set_column(P_ACCUMULATOR_MPA, vec![9.0, 9.5, 9.2]);
    let plot = RunPlot::from_trace("a.mcap", &trace, &[], &[]).expect("both columns");
    assert_eq!(plot.p_accumulator_mpa, Some(&[9.0, 9.5, 9.2][..]));
    let (w, h, _) = inspect(&figures::run_pressures(&plot, Lang::Ru).expect("draw"));
    assert_eq!((w, h), (1200, 720));
}

#[test]
fn regression_scatter_draws_table2s_line_only_for_the_pairs_it_was_computed_from() {
    let (pw, pa) = common::table1_peaks();
    let err = figures::regression_scatter(&pw[..10], &pa[..10], &common::table2(), Lang::En)
        .expect_err("Table 2 has 11 observations");
    let msg = err.to_string();
    assert!(msg.contains("10") && msg.contains("11"), "{msg}");
}

//! The HTML report and summary.json, checked as text (the browser test opens them for real).

mod common;

use base64::Engine as _;
use hydrobench_reports::{Lang, html, labels, summary_json, write_report, write_summary};

fn fixture_input(dir: &std::path::Path) -> std::path::PathBuf {
    let p = dir.join("run.mcap");
    std::fs::write(&p, b"abc").expect("write fixture input");
    p
}

#[test]
fn russian_report_has_the_papers_table_rows_and_values() {
    let dir = tempfile::tempdir().expect("tempdir");
    let report = common::sample_report(Lang::Ru, &fixture_input(dir.path()));
    let h = html::render(&report);
    // Every Table 1 row under its label; the paper's names (docs/model.md: Excel's Russian
    // Descriptive Statistics) of the rows tests/analyse_cli.rs does not print, and Table 2's.
    let rows = labels(Lang::Ru).stats.table1_rows;
    for row in rows.iter().chain(&[
        "Интервал",
        "Счет",
        "Уровень надежности(95,0%)",
        "Коэффициент регрессии",
        "R-квадрат",
        "Коэффициент Спирмена",
        "Коэффициент Пирсона",
    ]) {
        assert!(h.contains(&format!("<th>{row}</th>")), "row {row} missing");
    }
    // The paper's Table 1 as printed (decimal comma): mean 17,933 / 10,460, standard error
    // 0,3092 / 0,3199, median 17,5 (17,500 at 5 digits) / 10,235, variance 1,0518 / 1,1259,
    // excess 0,09976 / -0,3240. Table 2: 0,974 0,948 0,9736.
    for v in [
        "17,933", "10,460", "0,3092", "0,3199", "17,500", "10,235", "1,0518", "1,1259", "0,09976",
        "-0,3240", "0,9740", "0,9480", "0,9736", "#Н/Д",
    ] {
        assert!(h.contains(&format!(">{v}<")), "value {v} missing");
    }
    assert!(h.contains("<html lang=\"ru\">"));
}

#[test]
fn english_report_uses_excels_names() {
    let dir = tempfile::tempdir().expect("tempdir");
    let h = html::render(&common::sample_report(Lang::En, &fixture_input(dir.path())));
    for row in [
        "Mean",
        "Standard Error",
        "Kurtosis",
        "Skewness",
        "Confidence Level(95.0%)",
        "R-square",
    ] {
        assert!(h.contains(&format!("<th>{row}</th>")), "row {row} missing");
    }
    // Confidence level 95 %: scipy t.ppf(0.975, 10) * s / sqrt(11) = 0.68900 / 0.71283.
    assert!(h.contains(">0.6890<") && h.contains(">0.7128<"));
}

#[test]
fn hostile_metadata_is_escaped_everywhere() {
    let dir = tempfile::tempdir().expect("tempdir");
    let h = html::render(&common::sample_report(Lang::En, &fixture_input(dir.path())));
    assert!(!h.contains("<script"), "a <script> tag got through");
    assert!(!h.contains("<img src=x"), "a raw <img> got through");
    assert!(
        !h.contains("<b>Petrov"),
        "markup in the operator got through"
    );
    assert!(h.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
    assert!(h.contains("<th>&lt;key&gt;</th>"));
    assert!(h.contains("value &quot;quoted&quot; &#39;single&#39;"));
    assert!(h.contains("Иванов &amp; &lt;b&gt;Petrov&lt;/b&gt;"));
    // The condition of the stand: its row, the verdict's class, the evidence escaped.
    assert!(h.contains("<h2 id=\"condition\">Condition of the stand</h2>"));
    assert!(h.contains(
        "<td>with.mcap</td><td>with accumulator</td><td>P0</td><td class=\"alarm\">ALARM</td>"
    ));
    assert!(h.contains("-35.6 % &lt;b&gt;"), "evidence escaped");
}

#[test]
fn figures_are_embedded_as_the_same_png_bytes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let report = common::sample_report(Lang::Ru, &fixture_input(dir.path()));
    let h = html::render(&report);
    let uris: Vec<&str> = h
        .split("src=\"data:image/png;base64,")
        .skip(1)
        .map(|s| &s[..s.find('"').expect("closing quote")])
        .collect();
    assert_eq!(uris.len(), report.figures.len());
    for (uri, fig) in uris.iter().zip(&report.figures) {
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(uri)
            .expect("valid base64");
        assert_eq!(bytes, fig.png);
    }
    // Nothing is loaded from outside the file.
    assert!(!h.contains("http://") && !h.contains("https://") && !h.contains("src=\"/"));
}

#[test]
fn inputs_are_listed_with_their_sha256() {
    let dir = tempfile::tempdir().expect("tempdir");
    let input = fixture_input(dir.path());
    let h = html::render(&common::sample_report(Lang::En, &input));
    // FIPS 180-2 B.1: SHA-256("abc").
    let abc = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";
    assert_eq!(h.matches(abc).count(), 2, "file and in-memory input");
    assert!(h.contains(&html::escape(&input.display().to_string())));
    assert!(h.contains(concat!("<td>", env!("CARGO_PKG_VERSION"), "</td>")));
}

#[test]
fn seal_wear_flag_is_an_alarm_in_the_report() {
    let dir = tempfile::tempdir().expect("tempdir");
    let h = html::render(&common::sample_report(Lang::Ru, &fixture_input(dir.path())));
    // 0,52 <= 0,533: alarm; 0,61: OK.
    assert!(h.contains("<td class=\"alarm\">ТРЕВОГА</td><td>Логарифмический декремент колебаний давления</td><td class=\"num\">0,520</td>"));
    assert!(h.contains("<td class=\"ok\">норма</td><td>Логарифмический декремент колебаний давления</td><td class=\"num\">0,610</td>"));
}

#[test]
fn energy_table_totals_and_share() {
    let dir = tempfile::tempdir().expect("tempdir");
    let h = html::render(&common::sample_report(Lang::En, &fixture_input(dir.path())));
    // Totals of common::energy(): lift 11 * 60 + 0.5 * (1 + ... + 11) = 693 kJ; stored 242 kJ;
    // returned 11 * 18 + 0.1 * (4 * 1 + 4 * 2) = 199.2 kJ (c % 3 is 1 for c = 1, 4, 7, 10 and
    // 2 for c = 2, 5, 8, 11); delivered 3 kJ less per cycle: 199.2 - 33 = 166.2 kJ; share
    // delivered / lift 166.2 / 693 = 23.98 %.
    assert!(h.contains(
        "<tr><th>Total</th><td class=\"num\">693.000</td><td class=\"num\">242.000</td><td class=\"num\">199.200</td><td class=\"num\">166.200</td><td class=\"num\">24.0 %</td></tr>"
    ), "{}", &h[h.find("energy-table").expect("energy table")..][..2000]);
}

#[test]
fn summary_json_has_the_documented_keys_and_numbers() {
    let dir = tempfile::tempdir().expect("tempdir");
    let report = common::sample_report(Lang::Ru, &fixture_input(dir.path()));
    let path = write_summary(dir.path(), &summary_json(&report).expect("summary")).expect("write");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("read")).expect("json");
    assert_eq!(v["table1"]["without"]["mean"], 17.933);
    assert_eq!(v["table1"]["with"]["count"], 11);
    assert_eq!(v["table1"]["with"]["mode"], serde_json::Value::Null);
    assert_eq!(v["table2"]["r_squared"], 0.948);
    assert_eq!(v["accumulator_energy_share"], 0.3);
    let ratio = v["peak_ratio"].as_f64().expect("peak_ratio");
    assert!((ratio - 1.7144).abs() < 1e-4, "{ratio}"); // 17.933 / 10.46036 = 1.71438
    assert_eq!(v["cycles"].as_array().expect("cycles").len(), 22);
    assert_eq!(v["cycles"][11]["series"], "with");
    assert_eq!(v["cycles"][11]["peak_mpa"], 8.742);
    assert_eq!(v["energy"][0]["lift_j"], 60_500.0);
    assert_eq!(v["lang"], "ru");
    assert_eq!(v["residuals"][0]["phase"], "lift");
    assert_eq!(v["residuals"][1]["samples"], 100);
}

#[test]
fn residuals_by_phase_name_the_largest_and_what_the_model_lacks_there() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (lang, phase, share) in [(Lang::En, "lift", "69.2 %"), (Lang::Ru, "подъём", "69,2 %")]
    {
        let h = html::render(&common::sample_report(lang, &fixture_input(dir.path())));
        assert!(h.contains("id=\"residuals-table\""), "{lang:?}");
        // 225 / 325 of the squared residual lies in the lift, 100 / 325 = 30.8 % in the ringing.
        let cause = h
            .split("<p id=\"residuals-cause\">")
            .nth(1)
            .and_then(|s| s.split("</p>").next())
            .expect("the sentence");
        assert!(cause.contains(phase) && cause.contains(share), "{cause}");
        assert!(
            h.contains(if lang == Lang::En { "30.8 %" } else { "30,8 %" }),
            "{lang:?}"
        );
    }
}

#[test]
fn write_report_creates_the_folder_and_index_html() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("nested/report");
    for lang in [Lang::En, Lang::Ru] {
        let report = common::sample_report(lang, &fixture_input(dir.path()));
        let path = write_report(&out, &report).expect("write report");
        assert_eq!(path, out.join("index.html"));
        let text = std::fs::read_to_string(&path).expect("read back");
        assert!(text.starts_with("<!DOCTYPE html>"));
        // A copy to look at.
        let keep = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("report-{lang}"));
        write_report(&keep, &report).expect("keep a copy");
    }
}

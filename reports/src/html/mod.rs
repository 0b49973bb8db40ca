//! The HTML report: one self-contained `index.html` (figures as base64 data URIs, inline
//! CSS, no scripts, a Content-Security-Policy that forbids them anyway).
//!
//! Every string that can come from a recording or the command line (run names, operator,
//! notes, metadata keys and values, file paths, flag texts, figure captions) passes through
//! [`escape`]; only the crate's own fixed labels are written as markup. This module writes
//! the document around the sections; `sections` writes one function per section, in the
//! order they appear.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::i18n::labels;
use crate::{Report, Result};

mod sections;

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
    let l = &labels(lang).report;
    let mut h = String::with_capacity(1 << 20);
    let title = if report.title.is_empty() {
        l.title
    } else {
        &report.title
    };
    // Writing into a String cannot fail; the results of write! are ignored here and in
    // the sections.
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"{}\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; style-src 'unsafe-inline'\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        lang.code(),
        escape(title),
        escape(title)
    );
    if !report.generated.is_empty() {
        let _ = writeln!(h, "<p>{}: {}</p>", l.generated, escape(&report.generated));
    }
    sections::key_figures(&mut h, report);
    sections::runs(&mut h, report);
    if let Some(t1) = &report.table1 {
        sections::table1(&mut h, t1, lang, report.units);
    }
    if let Some(t2) = &report.table2 {
        sections::table2(&mut h, t2, lang);
        sections::residuals(&mut h, &report.residuals, lang, report.units);
    }
    if !report.cycles.is_empty() {
        sections::peaks(&mut h, report);
    }
    if !report.energy.is_empty() {
        sections::energy(&mut h, report);
    }
    sections::condition(&mut h, report);
    if let Some(d) = &report.design {
        sections::design(&mut h, d, lang);
    }
    sections::flags(&mut h, report);
    if !report.figures.is_empty() {
        sections::figures(&mut h, report);
    }
    sections::definitions(&mut h, report);
    sections::traceability(&mut h, report);
    let _ = writeln!(h, "<p>{}</p>\n</body>\n</html>", l.source);
    h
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
}

//! `--report-on-stop DIR` (and `--baseline FILE`) of `record` and `sim`: once the recording
//! is closed, its report (`index.html`, `summary.json`, the figures) and, with a baseline,
//! the drift gate's verdict (`check.json`) are written into DIR by the `hydrobench` binary
//! (beside this one, else on `PATH`): the recorder links no analysis.
//!
//! What is checked before the recording starts (bad input, exit 2): DIR is a folder, or can
//! be made one, that can be written and holds no report (unless `--force`), and the baseline
//! can be read. What fails after it (the `hydrobench` binary missing, the report or the gate
//! failing) never costs the recording: the file is complete, the error says what failed, and
//! the exit code is 3 ([`AfterRecording::ReportFailed`]); a gate that finds a drift is exit 1
//! ([`AfterRecording::GateFailed`]).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::{Context, Result, bail};

use crate::sink::output;

/// The analysis binary.
const HYDROBENCH: &str = "hydrobench";
/// The files of a report that an earlier one would have left (`index.html`,
/// `summary.json`) and the gate's verdict.
const REPORT_FILES: [&str; 3] = ["index.html", "summary.json", "check.json"];

/// The flags.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ReportArgs {
    /// When the recording is closed, write its report into this folder (index.html,
    /// summary.json and the figures, by `hydrobench report`: the binary beside this one or
    /// on PATH). The folder is made if needed; one that holds a report is refused unless
    /// --force. A failed report keeps the recording and exits 3.
    #[arg(long, value_name = "DIR")]
    pub report_on_stop: Option<PathBuf>,
    /// With --report-on-stop: also run the drift gate against this baseline (`hydrobench
    /// check --baseline`, from `hydrobench diagnose --save-baseline`); its verdict goes into
    /// DIR/check.json, a failed gate exits 1.
    #[arg(long, value_name = "BASE.toml", requires = "report_on_stop")]
    pub baseline: Option<PathBuf>,
}

/// What went wrong after a complete recording; it sets the exit code
/// (`crate::command::exit_code`).
#[derive(Debug)]
pub enum AfterRecording {
    /// The report (or the gate) could not be made: exit 3.
    ReportFailed(String),
    /// The report was written and the drift gate failed: exit 1.
    GateFailed(String),
}

impl std::fmt::Display for AfterRecording {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AfterRecording::ReportFailed(m) => write!(
                f,
                "the recording is complete; the report on stop failed: {m}"
            ),
            AfterRecording::GateFailed(m) => write!(
                f,
                "the recording and its report are complete; the drift gate failed: {m}"
            ),
        }
    }
}

impl std::error::Error for AfterRecording {}

/// A report to write when the recording stops (checked by [`ReportArgs::prepare`]).
#[derive(Debug)]
pub struct ReportOnStop {
    dir: PathBuf,
    baseline: Option<PathBuf>,
    /// The `hydrobench` binary, or why it was not found.
    binary: std::result::Result<PathBuf, String>,
}

impl ReportArgs {
    /// Checks what can be checked before the recording starts (see the module docs) and
    /// makes DIR; `None` without `--report-on-stop`. A missing `hydrobench` binary is a
    /// warning now (the recording can go on) and the report's failure at the end.
    pub fn prepare(&self, force: bool) -> Result<Option<ReportOnStop>> {
        let Some(dir) = &self.report_on_stop else {
            return Ok(None);
        };
        let flag = format!("--report-on-stop {}", dir.display());
        if dir.exists() && !dir.is_dir() {
            bail!("{flag}: exists and is not a folder");
        }
        for name in REPORT_FILES {
            let f = dir.join(name);
            if !force && f.symlink_metadata().is_ok() {
                bail!(
                    "{flag}: {} exists (a report is there): refusing to overwrite it (--force overwrites it)",
                    f.display()
                );
            }
        }
        std::fs::create_dir_all(dir).with_context(|| format!("{flag}: making the folder"))?;
        let probe = dir.join(format!(".hydrobench-probe-{}", std::process::id()));
        std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&probe)
            .with_context(|| format!("{flag}: the folder cannot be written"))?;
        let _ = std::fs::remove_file(&probe);
        if let Some(b) = &self.baseline {
            std::fs::File::open(b).with_context(|| format!("--baseline {}", b.display()))?;
        }
        let binary = find_binary(HYDROBENCH);
        if let Err(why) = &binary {
            status!("warning: {flag}: {why}; the recording goes on, the report will fail");
        }
        Ok(Some(ReportOnStop {
            dir: dir.clone(),
            baseline: self.baseline.clone(),
            binary,
        }))
    }
}

impl ReportOnStop {
    /// The report folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Writes the report of the closed recording `files` (and the gate's verdict); its
    /// error is an [`AfterRecording`].
    pub fn run(&self, files: &[PathBuf]) -> Result<()> {
        let exe = self
            .binary
            .as_ref()
            .map_err(|why| AfterRecording::ReportFailed(why.clone()))?;
        status!("report on stop: {} ...", self.dir.display());
        let out = Command::new(exe)
            .arg("report")
            .args(files)
            .arg("--out")
            .arg(&self.dir)
            .stdin(Stdio::null())
            .output()
            .map_err(|e| AfterRecording::ReportFailed(format!("running {}: {e}", exe.display())))?;
        relay(&out.stderr);
        if !out.status.success() {
            return Err(AfterRecording::ReportFailed(format!(
                "{} report exited with {}: {}",
                exe.display(),
                out.status,
                last_error(&out.stderr)
            ))
            .into());
        }
        status!("report: {}", self.dir.join("index.html").display());
        let Some(baseline) = &self.baseline else {
            return Ok(());
        };
        let out = Command::new(exe)
            .arg("check")
            .args(files)
            .arg("--baseline")
            .arg(baseline)
            .arg("--json")
            .stdin(Stdio::null())
            .output()
            .map_err(|e| AfterRecording::ReportFailed(format!("running {}: {e}", exe.display())))?;
        relay(&out.stderr);
        let code = out.status.code();
        if !matches!(code, Some(0 | 1)) {
            return Err(AfterRecording::ReportFailed(format!(
                "{} check --baseline {} exited with {}: {}",
                exe.display(),
                baseline.display(),
                out.status,
                last_error(&out.stderr)
            ))
            .into());
        }
        let verdict = self.dir.join("check.json");
        // checked to be free before the recording, and ours since: written over
        output::create(&verdict, true)
            .and_then(|mut f| {
                f.write_all(&out.stdout)
                    .map_err(|e| crate::Error::file(format!("writing {}", verdict.display()), e))
            })
            .map_err(|e| AfterRecording::ReportFailed(e.to_string()))?;
        let failures = gate_failures(&out.stdout);
        if code == Some(0) {
            status!(
                "drift gate (check --baseline {}): passed; {}",
                baseline.display(),
                verdict.display()
            );
            return Ok(());
        }
        for f in &failures {
            status!("FAIL {f}");
        }
        Err(AfterRecording::GateFailed(format!(
            "{} failure(s) against {} (each above; {})",
            failures.len(),
            baseline.display(),
            verdict.display()
        ))
        .into())
    }
}

/// `hydrobench check --json`'s failures, each with its file.
fn gate_failures(stdout: &[u8]) -> Vec<String> {
    let Ok(v) = serde_json::from_slice::<serde_json::Value>(stdout) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for f in v["files"].as_array().into_iter().flatten() {
        let path = f["path"].as_str().unwrap_or("");
        for x in f["failures"].as_array().into_iter().flatten() {
            out.push(format!("{path}: {}", x.as_str().unwrap_or("")));
        }
    }
    out
}

/// The child's stderr, on ours.
fn relay(stderr: &[u8]) {
    let text = String::from_utf8_lossy(stderr);
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        status!("  {line}");
    }
}

/// The child's last `error:` line (else its last line).
fn last_error(stderr: &[u8]) -> String {
    let text = String::from_utf8_lossy(stderr);
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    lines
        .iter()
        .rev()
        .find(|l| l.starts_with("error:"))
        .or(lines.last())
        .map_or_else(|| "no message".to_owned(), |l| (*l).to_owned())
}

/// `name` beside this binary, else the first on `PATH`; or why neither is there.
pub fn find_binary(name: &str) -> std::result::Result<PathBuf, String> {
    let beside = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(|d| d.join(name)));
    let on_path = std::env::var_os("PATH")
        .into_iter()
        .flat_map(|p| std::env::split_paths(&p).collect::<Vec<_>>())
        .map(|d| d.join(name));
    beside.into_iter().chain(on_path).find(|p| p.is_file()).ok_or_else(|| {
        format!(
            "the {name} binary (the analysis) is neither beside this binary nor on PATH: build it with `cargo build --release -p hydrobench` or install it with `cargo install --path .`"
        )
    })
}

//! The sink of `record`, `import` and `sim --out`: a plain recording ([`FileSink`]) or a
//! triggered one ([`TriggerSink`], `--trigger`), and SIGHUP, which closes the current file
//! (complete, indexed) and starts the next one.
// The flags' doc comments are clap's help texts, where `[s]` is a unit, not a link.
#![allow(rustdoc::broken_intra_doc_links)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};

use crate::frame::Frame;
use crate::sink::{Counters, FileSink, Rotation, Sink, SinkOptions, Tap};
use crate::stand::{Role, StandConfig};
use crate::tare::Meter;
use hydrobench_store::trigger::{Mode, Outside, SpanFiles, TriggerSink, TriggerSpec};

use super::files::StandFiles;

/// `--outside`: the frames outside every span.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OutsideArg {
    /// Not written (the files' `trigger` records count them).
    Discard,
    /// Written: the whole stream goes into --out too.
    Keep,
}

/// Triggered recording (`--trigger`, docs/triggers.md).
#[derive(clap::Args, Debug, Clone)]
pub struct TriggerArgs {
    /// Write only the spans around a trigger: a condition on stand roles, e.g.
    /// 'p_piston > 15MPa', 'rising p_piston >= 150bar', 'phi > 30deg and p_rod < 2MPa'
    /// (rising/falling: the crossing only; and/or), or `cycle` (each lift-hold-lower cycle
    /// as `hydrobench analyse` segments it). Each span is its own file stem-001.mcap, ...
    /// beside --out (see --trigger-mark, --outside).
    #[arg(long, value_name = "CONDITION|cycle")]
    pub trigger: Option<String>,
    /// Time kept before a trigger (5s, 500ms; at most 60 s: the ring buffer's limit).
    #[arg(long, requires = "trigger", default_value = "5s")]
    pub pre: String,
    /// Time written after a trigger (a trigger within it extends the span).
    #[arg(long, requires = "trigger", default_value = "10s")]
    pub post: String,
    /// One file --out with every span marked on /events (kind mark, source trigger) instead
    /// of a file per span.
    #[arg(long, requires = "trigger")]
    pub trigger_mark: bool,
    /// The frames outside every span: discard (the default with a file per span) or keep
    /// (the default with --trigger-mark: the whole stream in --out).
    #[arg(long, requires = "trigger", value_enum)]
    pub outside: Option<OutsideArg>,
}

/// Why `--tare` and `--trigger` do not go together.
const TARE_WITH_TRIGGER: &str = "--tare with --trigger: the zeros are measured over the first frames of a recording, which a triggered span does not start with; record the tare without --trigger";

/// A flag that SIGHUP sets (the recorder then starts its next file).
fn hup_flag() -> Result<Arc<AtomicBool>> {
    let hup = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGHUP, Arc::clone(&hup))
        .context("installing the SIGHUP handler")?;
    Ok(hup)
}

impl TriggerArgs {
    /// The recording of `files` into `out` (`run` metadata, options, rotation): triggered
    /// with `--trigger`, else plain. SIGHUP starts the next file from here on.
    pub fn recorder(
        &self,
        out: &Path,
        files: &StandFiles,
        run: &BTreeMap<String, String>,
        opts: SinkOptions,
        rotation: Rotation,
    ) -> Result<Recorder> {
        let hup = hup_flag()?;
        let Some(text) = &self.trigger else {
            let sink = FileSink::create(
                out,
                files.decoder.clone(),
                &files.dbc,
                &files.stand_text,
                run,
                opts,
                rotation,
            )
            // The sink's errors name the file it creates (with --rotate-* not `out`).
            .context("starting the recording")?;
            return Ok(Recorder {
                inner: Inner::Plain(Box::new(sink)),
                hup,
            });
        };
        let spec = self.spec(text, &files.stand)?;
        let mode = if self.trigger_mark {
            Mode::Marks
        } else {
            Mode::Files
        };
        let outside = match (self.outside, mode) {
            (Some(OutsideArg::Keep), _) | (None, Mode::Marks) => Outside::Keep,
            (Some(OutsideArg::Discard), _) | (None, Mode::Files) => Outside::Discard,
        };
        let span_files = SpanFiles {
            decoder: files.decoder.clone(),
            dbc: files.dbc.clone(),
            stand_text: files.stand_text.clone(),
            run: run.clone(),
            opts,
        };
        let sink = TriggerSink::create(out, spec, mode, outside, span_files, rotation)
            .context("starting the triggered recording")?;
        Ok(Recorder {
            inner: Inner::Triggered(Box::new(sink)),
            hup,
        })
    }

    /// `--trigger`, `--pre`, `--post` parsed for `stand` (before any work is done).
    pub fn spec(&self, text: &str, stand: &StandConfig) -> Result<TriggerSpec> {
        Ok(TriggerSpec::parse(text, &self.pre, &self.post, stand)?)
    }

    /// Refuses a bad trigger early (before a simulation or a CANopen survey), and a
    /// trigger with a tare (`tare`: `--tare` is given).
    pub fn check(&self, stand: &StandConfig, tare: bool) -> Result<()> {
        let Some(text) = &self.trigger else {
            return Ok(());
        };
        self.spec(text, stand)?;
        if tare {
            bail!("{TARE_WITH_TRIGGER}");
        }
        Ok(())
    }
}

/// Both boxed: a sink is large and moved once.
enum Inner {
    Plain(Box<FileSink>),
    Triggered(Box<TriggerSink>),
}

/// The recording a command writes: see the module docs.
pub struct Recorder {
    inner: Inner,
    hup: Arc<AtomicBool>,
}

/// What a progress display reads of a recording while it is written.
pub trait RecordingStatus: Sink {
    /// Counters of the file being written.
    fn counters(&self) -> Option<&Counters>;
    /// The latest valid value of a role.
    fn latest(&self, role: Role) -> Option<f64>;
    /// The file the recorder's own JSON channels (`/cycles`) go into: the file itself, or a
    /// triggered recording's continuous one; `None` when each span is a file of its own.
    fn own_channels(&mut self) -> Option<&mut FileSink>;
}

impl RecordingStatus for FileSink {
    fn counters(&self) -> Option<&Counters> {
        FileSink::counters(self)
    }
    fn latest(&self, role: Role) -> Option<f64> {
        FileSink::latest(self, role)
    }
    fn own_channels(&mut self) -> Option<&mut FileSink> {
        Some(self)
    }
}

impl RecordingStatus for Recorder {
    fn counters(&self) -> Option<&Counters> {
        Recorder::counters(self)
    }
    fn latest(&self, role: Role) -> Option<f64> {
        Recorder::latest(self, role)
    }
    fn own_channels(&mut self) -> Option<&mut FileSink> {
        match &mut self.inner {
            Inner::Plain(s) => Some(&mut **s),
            Inner::Triggered(t) => t.continuous(),
        }
    }
}

impl Recorder {
    /// The output name (a pattern expanded).
    pub fn out(&self) -> &Path {
        match &self.inner {
            Inner::Plain(s) => s.out(),
            Inner::Triggered(t) => t.out(),
        }
    }

    /// Counters of the file being written.
    pub fn counters(&self) -> Option<&Counters> {
        match &self.inner {
            Inner::Plain(s) => s.counters(),
            Inner::Triggered(t) => t.counters(),
        }
    }

    /// The latest valid value of a role.
    pub fn latest(&self, role: Role) -> Option<f64> {
        match &self.inner {
            Inner::Plain(s) => s.latest(role),
            Inner::Triggered(t) => t.latest(role),
        }
    }

    /// Adds a source's counters to the `acquisition` record.
    pub fn add_acquisition(&mut self, extra: BTreeMap<String, String>) -> Result<()> {
        match &mut self.inner {
            Inner::Plain(s) => s.add_acquisition(extra)?,
            Inner::Triggered(t) => t.add_acquisition(extra)?,
        }
        Ok(())
    }

    /// Sends the messages written to `tap` (`--live`): a triggered recording needs a file
    /// that is written as the frames come (`--outside keep` or `--trigger-mark`).
    pub fn set_tap(&mut self, tap: Box<dyn Tap>) -> Result<()> {
        match &mut self.inner {
            Inner::Plain(s) => s.set_tap(tap)?,
            Inner::Triggered(t) => match t.continuous() {
                Some(c) => c.set_tap(tap)?,
                None => bail!(
                    "--live with --trigger: each span is written once it is decided; add --outside keep (or --trigger-mark) to watch the whole stream live"
                ),
            },
        }
        Ok(())
    }

    /// Measures the tare at the start (`--tare`); refused with a trigger.
    pub fn set_tare(&mut self, tare: Meter) -> Result<()> {
        match &mut self.inner {
            Inner::Plain(s) => s.set_tare(tare),
            Inner::Triggered(_) => bail!("{TARE_WITH_TRIGGER}"),
        }
        Ok(())
    }

    /// Finishes every file; the files written and their counters.
    pub fn finish(self) -> hydrobench_store::Result<(Vec<PathBuf>, Counters)> {
        match self.inner {
            Inner::Plain(s) => (*s).finish(),
            Inner::Triggered(t) => t.finish(),
        }
    }

    /// SIGHUP: the next file, when one was asked for since the last look.
    fn rotate_on_hup(&mut self) -> hydrobench_store::Result<()> {
        if !self.hup.swap(false, Ordering::Relaxed) {
            return Ok(());
        }
        let sink = match &mut self.inner {
            Inner::Plain(s) => Some(&mut **s),
            Inner::Triggered(t) => t.continuous(),
        };
        match sink {
            Some(s) => {
                s.start_next_file()?;
                status!("SIGHUP: started the next file");
            }
            None => status!("SIGHUP: nothing to close: every span is a file of its own"),
        }
        Ok(())
    }

    fn sink(&mut self) -> &mut dyn Sink {
        match &mut self.inner {
            Inner::Plain(s) => &mut **s,
            Inner::Triggered(t) => &mut **t,
        }
    }
}

impl Sink for Recorder {
    fn interface(&mut self, iface: u16, name: &str) -> hydrobench_store::Result<()> {
        self.sink().interface(iface, name)
    }
    fn frame(&mut self, frame: &Frame) -> hydrobench_store::Result<()> {
        self.rotate_on_hup()?;
        self.sink().frame(frame)
    }
    fn drop_report(
        &mut self,
        t_ns: u64,
        iface: u16,
        dropped: u32,
        total: u32,
    ) -> hydrobench_store::Result<()> {
        self.sink().drop_report(t_ns, iface, dropped, total)
    }
    fn notice(&mut self, t_ns: u64, iface: u16, message: &str) -> hydrobench_store::Result<()> {
        self.sink().notice(t_ns, iface, message)
    }
    fn bad_line(&mut self) -> hydrobench_store::Result<()> {
        self.sink().bad_line()
    }
    fn idle(&mut self) -> hydrobench_store::Result<()> {
        self.rotate_on_hup()?;
        self.sink().idle()
    }
}

//! [`TriggerSink`]: a [`Sink`] that decides, frame by frame, which spans of the stream are
//! written, and writes them through [`FileSink`]s (one per span, or one with markers). The
//! cycles of `--trigger cycle` are those of `hydrobench_cycles::stream` ([`CycleStream`]),
//! fed the samples this sink decodes; a cycle's span is [`CycleSpan`] with the windows.

use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};

use super::expr::Evaluator;
use super::spec::{Mode, Outside, Trigger, TriggerSpec};
use crate::sink::output::{self, Pattern};
use crate::sink::{Counters, FileSink, Rotation, Sink, SinkOptions};
use crate::{Error, Result};
use hydrobench_can::decode::{Decoder, Sample, SampleStatus};
use hydrobench_can::frame::Frame;
use hydrobench_can::stand::Role;
use hydrobench_cycles::stream::{CycleSpan, CycleStream, FinalCycle};
use hydrobench_cycles::{CycleOptions, EnergyParams};
use hydrobench_model::bench::key;
use hydrobench_model::params::Params;

/// What every file of a triggered recording is made of: the stand files, the run metadata
/// and the sink options of [`FileSink::create`].
#[derive(Clone)]
pub struct SpanFiles {
    /// The decoder of `dbc`.
    pub decoder: Decoder,
    /// The DBC text attached.
    pub dbc: String,
    /// The stand.toml text attached.
    pub stand_text: String,
    /// The `run` metadata (the `trigger.*` keys are added).
    pub run: BTreeMap<String, String>,
    /// Sink options (`overwrite` is `--force`).
    pub opts: SinkOptions,
}

impl SpanFiles {
    fn create(
        &self,
        path: &Path,
        rotation: Rotation,
        extra: &BTreeMap<String, String>,
    ) -> Result<FileSink> {
        let mut run = self.run.clone();
        run.extend(extra.iter().map(|(k, v)| (k.clone(), v.clone())));
        FileSink::create(
            path,
            self.decoder.clone(),
            &self.dbc,
            &self.stand_text,
            &run,
            self.opts,
            rotation,
        )
    }
}

/// An event held in the ring until it is known to be inside or outside every span.
enum Item {
    Frame(Frame),
    Drop {
        t_ns: u64,
        iface: u16,
        dropped: u32,
        total: u32,
    },
    Notice {
        t_ns: u64,
        iface: u16,
        message: String,
    },
}

impl Item {
    fn t_ns(&self) -> u64 {
        match self {
            Item::Frame(f) => f.t_ns,
            Item::Drop { t_ns, .. } | Item::Notice { t_ns, .. } => *t_ns,
        }
    }

    fn write(&self, sink: &mut FileSink) -> Result<()> {
        match self {
            Item::Frame(f) => sink.frame(f),
            Item::Drop {
                t_ns,
                iface,
                dropped,
                total,
            } => sink.drop_report(*t_ns, *iface, *dropped, *total),
            Item::Notice {
                t_ns,
                iface,
                message,
            } => sink.notice(*t_ns, *iface, message),
        }
    }
}

/// A span asked for: [start, end] of frame time, both ends included.
struct Span {
    start: u64,
    end: u64,
    /// The first firing (or the first cycle's lift start).
    first_trigger_ns: u64,
    triggers: u64,
    /// Cycles in the span (`cycle`).
    cycles: Vec<usize>,
    cut: bool,
    /// Its number, once opened.
    number: Option<usize>,
    /// Its file ([`Mode::Files`]), once opened.
    file: Option<FileSink>,
}

/// The triggered recording (see the [`super`] docs). Frames come in through [`Sink`];
/// those that may still fall into a span wait in a ring; each is written once it is known
/// to be inside one, or dropped from the ring once it is known to be outside every span
/// (with [`Outside::Keep`] it was written to the continuous file as it came).
pub struct TriggerSink {
    spec: TriggerSpec,
    mode: Mode,
    outside: Outside,
    files: SpanFiles,
    eval: Option<Evaluator>,
    watch: Option<CycleStream>,
    /// The `--out` name expanded: the continuous file's name, the stem of the span files.
    base: PathBuf,
    interfaces: Vec<String>,
    /// Marks+keep writes every frame at once: no ring.
    ring: Option<VecDeque<Item>>,
    /// The spans not yet closed, in order of their start (and of their end).
    spans: VecDeque<Span>,
    /// The one file: every frame with [`Outside::Keep`], the spans' frames in
    /// [`Mode::Marks`] with [`Outside::Discard`].
    continuous: Option<FileSink>,
    /// Every frame goes into `continuous` as it comes.
    continuous_live: bool,
    now_ns: u64,
    opened: usize,
    written: Vec<PathBuf>,
    totals: Counters,
    discarded: u64,
    bad_lines: u64,
    samples: Vec<Sample>,
    latest: [Option<f64>; Role::COUNT],
}

impl TriggerSink {
    /// Starts a triggered recording into `out` (a name or an `--out` pattern): with
    /// [`Mode::Files`] the spans go to `stem-001.mcap`, ... beside it (and with
    /// [`Outside::Keep`] the whole stream to `out`); with [`Mode::Marks`] everything (or,
    /// discarding, the spans) to `out`, rotated by `rotation`. No file is overwritten
    /// without [`SinkOptions::overwrite`].
    pub fn create(
        out: &Path,
        spec: TriggerSpec,
        mode: Mode,
        outside: Outside,
        files: SpanFiles,
        rotation: Rotation,
    ) -> Result<TriggerSink> {
        if mode == Mode::Files && rotation != Rotation::default() {
            return Err(Error::Trigger(
                "--rotate-* with --trigger: each span is already its own file (use --trigger-mark for one rotated file with markers)".into(),
            ));
        }
        let mut files = files;
        files.run.extend(spec.metadata(mode, outside));
        let continuous = match (mode, outside) {
            (Mode::Files, Outside::Discard) => None,
            (Mode::Files, Outside::Keep) => {
                Some(files.create(out, Rotation::default(), &BTreeMap::new())?)
            }
            (Mode::Marks, _) => Some(files.create(out, rotation, &BTreeMap::new())?),
        };
        let base = match &continuous {
            Some(c) => c.out().to_owned(),
            None => free_base(out, files.opts.overwrite)?,
        };
        let (eval, watch) = match &spec.trigger {
            Trigger::Condition(c) => (Some(Evaluator::new(c.clone())), None),
            Trigger::Cycle => {
                let origin = files
                    .run
                    .get(key::TRACE_ORIGIN_NS)
                    .and_then(|s| s.parse().ok());
                // the measures come with the spans: the analysis' defaults
                let params = Params::lv184a10()
                    .map_err(|e| Error::Trigger(format!("cycle: built-in parameters: {e}")))?;
                let energy = EnergyParams::from_params(&params);
                (
                    None,
                    Some(CycleStream::new(CycleOptions::default(), energy, origin)),
                )
            }
        };
        let continuous_live = outside == Outside::Keep;
        Ok(TriggerSink {
            ring: (!(mode == Mode::Marks && continuous_live)).then(VecDeque::new),
            spec,
            mode,
            outside,
            files,
            eval,
            watch,
            base,
            interfaces: Vec::new(),
            spans: VecDeque::new(),
            continuous,
            continuous_live,
            now_ns: 0,
            opened: 0,
            written: Vec::new(),
            totals: Counters::default(),
            discarded: 0,
            bad_lines: 0,
            samples: Vec::new(),
            latest: [None; Role::COUNT],
        })
    }

    /// The `--out` name, expanded.
    pub fn out(&self) -> &Path {
        &self.base
    }

    /// The file that holds the whole stream or the markers, if any (for a live view, a
    /// SIGHUP, the source's counters).
    pub fn continuous(&mut self) -> Option<&mut FileSink> {
        self.continuous.as_mut()
    }

    /// Counters of the file being written (the continuous one, else the open span's).
    pub fn counters(&self) -> Option<&Counters> {
        self.continuous
            .as_ref()
            .or(self.spans.iter().find_map(|s| s.file.as_ref()))
            .and_then(FileSink::counters)
    }

    /// The latest valid value of a role (every frame, in or outside the spans).
    pub fn latest(&self, role: Role) -> Option<f64> {
        self.latest[role.index()]
    }

    /// Spans opened so far.
    pub fn spans(&self) -> usize {
        self.opened
    }

    /// Frames outside every span that were not written so far.
    pub fn discarded(&self) -> u64 {
        self.discarded
    }

    /// Adds `extra` to the `acquisition` record of the continuous file, else of the open
    /// span's.
    pub fn add_acquisition(&mut self, extra: BTreeMap<String, String>) -> Result<()> {
        let open = self.spans.iter_mut().find_map(|s| s.file.as_mut());
        match self.continuous.as_mut().or(open) {
            Some(f) => f.add_acquisition(extra),
            None => Ok(()),
        }
    }

    /// Asks for [start, end]. A condition's span merges with the last one when they
    /// overlap or touch (a trigger in the post window extends it); each cycle is a span of
    /// its own (its pre and post windows may overlap its neighbours').
    fn want(&mut self, start: u64, end: u64, trigger_ns: u64, cycle: Option<&CycleSpan>) {
        if let Some(last) = self.spans.back_mut()
            && cycle.is_none()
            && start <= last.end.saturating_add(1)
        {
            last.end = last.end.max(end);
            last.triggers += 1;
            return;
        }
        self.spans.push_back(Span {
            start,
            end,
            first_trigger_ns: trigger_ns,
            triggers: 1,
            cycles: cycle.map(|c| c.cycle).into_iter().collect(),
            cut: cycle.is_some_and(|c| c.cut),
            number: None,
            file: None,
        });
    }

    fn want_cycles(&mut self, cycles: Vec<FinalCycle>) {
        for c in cycles.into_iter().map(|f| f.span) {
            let (pre, post) = (self.spec.pre_ns, self.spec.post_ns);
            self.want(
                c.start_ns.saturating_sub(pre),
                c.end_ns.saturating_add(post),
                c.lift_start_ns,
                Some(&c),
            );
        }
    }

    /// No span asked for later starts before this \[ns\].
    fn horizon(&self) -> u64 {
        let earliest = match &self.watch {
            Some(w) => w
                .earliest_start_ns()
                .unwrap_or(self.now_ns)
                .min(self.now_ns),
            None => self.now_ns,
        };
        earliest.saturating_sub(self.spec.pre_ns)
    }

    /// Decodes `frame` for the trigger; asks for the spans it fires.
    fn observe(&mut self, frame: &Frame) -> Result<()> {
        self.samples.clear();
        let samples = &mut self.samples;
        self.files.decoder.decode(frame, &mut |s| {
            if s.role.is_some() {
                samples.push(s);
            }
        });
        let mut read = false;
        for s in &self.samples {
            let Some(role) = s.role else { continue };
            let value = (s.status == SampleStatus::Valid).then_some(s.value);
            if let Some(v) = value {
                self.latest[role.index()] = Some(v);
            }
            if let Some(e) = self.eval.as_mut()
                && e.condition().reads(role)
            {
                e.set(role, value);
                read = true;
            }
        }
        if read && self.eval.as_mut().is_some_and(Evaluator::fires) {
            let t = frame.t_ns;
            self.want(
                t.saturating_sub(self.spec.pre_ns),
                t.saturating_add(self.spec.post_ns),
                t,
                None,
            );
        }
        if let Some(w) = self.watch.as_mut() {
            for s in &self.samples {
                if let Some(role) = s.role {
                    let value = match s.status {
                        SampleStatus::Valid => s.value,
                        _ => f64::NAN,
                    };
                    w.push(s.t_ns, role, value);
                }
            }
            w.frame(frame.t_ns);
            let cycles = w.poll().map_err(cycle_error)?;
            self.want_cycles(cycles);
        }
        Ok(())
    }

    /// Moves what is decided out of the ring: a frame older than the horizon goes into
    /// every span that holds it, or nowhere; a span that ends before the horizon is closed.
    /// At the `end` everything is decided.
    fn drain(&mut self, end: bool) -> Result<()> {
        let h = if end { u64::MAX } else { self.horizon() };
        while let Some(t) = self
            .ring
            .as_ref()
            .and_then(|r| r.front().map(Item::t_ns))
            .filter(|&t| t < h)
        {
            let item = self.pop()?;
            let mut inside = false;
            for i in 0..self.spans.len() {
                let span = &self.spans[i];
                if span.start > t {
                    break;
                }
                if t > span.end {
                    continue;
                }
                inside = true;
                if span.number.is_none() {
                    self.open_span(i)?;
                }
                if let Some(f) = self.spans[i].file.as_mut() {
                    item.write(f)?;
                }
            }
            if self.mode == Mode::Marks
                && !self.continuous_live
                && inside
                && let Some(c) = self.continuous.as_mut()
            {
                item.write(c)?;
            }
            if !inside && matches!(item, Item::Frame(_)) && !self.continuous_live {
                self.discarded += 1;
            }
        }
        // every frame up to a span's end is written once the horizon is past it
        while self.spans.front().is_some_and(|s| s.end < h) {
            self.close_span()?;
        }
        Ok(())
    }

    fn pop(&mut self) -> Result<Item> {
        self.ring
            .as_mut()
            .and_then(VecDeque::pop_front)
            .ok_or_else(|| Error::Trigger("the ring buffer is empty".into()))
    }

    fn mark(&mut self, t_ns: u64, n: usize, edge: &str, text: String) -> Result<()> {
        let Some(c) = self.continuous.as_mut() else {
            return Ok(());
        };
        c.write_event(
            t_ns,
            &serde_json::json!({
                "kind": "mark",
                "source": "trigger",
                "text": text,
                "span": n,
                "edge": edge,
                "condition": self.spec.text,
            }),
        )
    }

    fn open_span(&mut self, i: usize) -> Result<()> {
        self.opened += 1;
        let n = self.opened;
        self.spans[i].number = Some(n);
        match self.mode {
            Mode::Files => {
                let path = output::rotation_name(&self.base, n);
                let mut extra = BTreeMap::new();
                extra.insert("trigger.span".to_owned(), n.to_string());
                let mut f = self.files.create(&path, Rotation::default(), &extra)?;
                for (k, name) in self.interfaces.iter().enumerate() {
                    let k = u16::try_from(k)
                        .map_err(|_| Error::Recording("more than 65535 interfaces".into()))?;
                    f.interface(k, name)?;
                }
                self.spans[i].file = Some(f);
            }
            Mode::Marks => {
                let (start, text) = (self.spans[i].start, format!("trigger span {n} start"));
                self.mark(start, n, "start", text)?;
            }
        }
        Ok(())
    }

    /// The `trigger` record of a span.
    fn record(&self, span: &Span) -> BTreeMap<String, String> {
        let mut r = BTreeMap::new();
        r.insert("span".into(), span.number.unwrap_or(0).to_string());
        r.insert("start_ns".into(), span.start.to_string());
        r.insert("end_ns".into(), span.end.to_string());
        r.insert("first_trigger_ns".into(), span.first_trigger_ns.to_string());
        r.insert("triggers".into(), span.triggers.to_string());
        if !span.cycles.is_empty() {
            let list: Vec<String> = span.cycles.iter().map(ToString::to_string).collect();
            r.insert("cycles".into(), list.join(","));
        }
        if span.cut {
            r.insert("cycle_start_cut".into(), "true".into());
        }
        r.insert("outside".into(), self.outside.as_str().into());
        r.insert("discarded_frames_so_far".into(), self.discarded.to_string());
        r
    }

    fn close_span(&mut self) -> Result<()> {
        if self.spans.front().is_some_and(|s| s.number.is_none()) {
            if self.ring.is_some() {
                // no frame fell into it (the stream had a gap there): nothing to write
                self.spans.pop_front();
                return Ok(());
            }
            // every frame is in the continuous file already: the span is marked now
            self.open_span(0)?;
        }
        let Some(mut span) = self.spans.pop_front() else {
            return Ok(());
        };
        let record = self.record(&span);
        if let Some(mut f) = span.file.take() {
            f.write_metadata("trigger", &record)?;
            let (files, counters) = f.finish()?;
            self.written.extend(files);
            self.totals.add(&counters);
        }
        if self.mode == Mode::Marks {
            let n = span.number.unwrap_or(0);
            self.mark(span.end, n, "end", format!("trigger span {n} end"))?;
            if let Some(c) = self.continuous.as_mut() {
                c.write_metadata("trigger", &record)?;
            }
        }
        Ok(())
    }

    fn push(&mut self, item: Item) {
        if let Some(r) = self.ring.as_mut() {
            r.push_back(item);
        }
    }

    /// Writes what is left: the cycle the stream ended in, every span, the continuous
    /// file's summary. Returns the files written (spans in order, then the continuous
    /// file) and their counters (of the continuous file when it holds every frame).
    pub fn finish(mut self) -> Result<(Vec<PathBuf>, Counters)> {
        if let Some(w) = self.watch.as_mut() {
            let cycles = w.finish().map_err(cycle_error)?;
            self.want_cycles(cycles);
        }
        self.drain(true)?;
        while !self.spans.is_empty() {
            self.close_span()?;
        }
        let mut files = std::mem::take(&mut self.written);
        let mut totals = std::mem::take(&mut self.totals);
        if let Some(mut c) = self.continuous.take() {
            let mut summary = BTreeMap::new();
            summary.insert("spans".to_owned(), self.opened.to_string());
            summary.insert("outside".to_owned(), self.outside.as_str().to_owned());
            summary.insert("discarded_frames".to_owned(), self.discarded.to_string());
            c.write_metadata("trigger_summary", &summary)?;
            let (cf, cc) = c.finish()?;
            files.extend(cf);
            if self.continuous_live {
                totals = cc;
            } else {
                totals.add(&cc);
            }
        }
        totals.bad_lines = totals.bad_lines.max(self.bad_lines);
        Ok((files, totals))
    }
}

/// The cycle watch's failure (the trace of the stream, not one cycle's measures).
fn cycle_error(e: hydrobench_cycles::Error) -> Error {
    Error::Trigger(format!("cycle: {e}"))
}

/// `out` expanded when no file takes its name: a `{n}` pattern's lowest number with no
/// span files; else `out`, whose span files must not exist (without `overwrite`).
fn free_base(out: &Path, overwrite: bool) -> Result<PathBuf> {
    let pattern = Pattern::parse(out);
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i128);
    if pattern.numbered() {
        for n in 1..=99_999 {
            let p = pattern.expand(now, n);
            if !p.exists() && output::existing_rotation(&p).is_none() {
                return Ok(p);
            }
        }
        return Err(Error::Recording(format!(
            "{}: numbers 1 to 99999 are all taken",
            out.display()
        )));
    }
    let p = pattern.expand(now, 0);
    if !overwrite && let Some(path) = output::existing_rotation(&p) {
        return Err(Error::Exists { path });
    }
    Ok(p)
}

impl Sink for TriggerSink {
    fn interface(&mut self, iface: u16, name: &str) -> Result<()> {
        self.interfaces.push(name.to_owned());
        if let Some(c) = self.continuous.as_mut() {
            c.interface(iface, name)?;
        }
        for f in self.spans.iter_mut().filter_map(|s| s.file.as_mut()) {
            f.interface(iface, name)?;
        }
        Ok(())
    }

    fn frame(&mut self, frame: &Frame) -> Result<()> {
        self.now_ns = self.now_ns.max(frame.t_ns);
        self.observe(frame)?;
        if self.continuous_live
            && let Some(c) = self.continuous.as_mut()
        {
            c.frame(frame)?;
        }
        self.push(Item::Frame(*frame));
        self.drain(false)
    }

    fn drop_report(&mut self, t_ns: u64, iface: u16, dropped: u32, total: u32) -> Result<()> {
        if self.continuous_live
            && let Some(c) = self.continuous.as_mut()
        {
            c.drop_report(t_ns, iface, dropped, total)?;
        }
        self.push(Item::Drop {
            t_ns,
            iface,
            dropped,
            total,
        });
        Ok(())
    }

    fn notice(&mut self, t_ns: u64, iface: u16, message: &str) -> Result<()> {
        if self.continuous_live
            && let Some(c) = self.continuous.as_mut()
        {
            c.notice(t_ns, iface, message)?;
        }
        self.push(Item::Notice {
            t_ns,
            iface,
            message: message.to_owned(),
        });
        Ok(())
    }

    fn bad_line(&mut self) -> Result<()> {
        self.bad_lines += 1;
        match self.continuous.as_mut() {
            Some(c) => c.bad_line(),
            None => Ok(()),
        }
    }

    fn idle(&mut self) -> Result<()> {
        if let Some(c) = self.continuous.as_mut() {
            c.idle()?;
        }
        for f in self.spans.iter_mut().filter_map(|s| s.file.as_mut()) {
            f.idle()?;
        }
        Ok(())
    }
}

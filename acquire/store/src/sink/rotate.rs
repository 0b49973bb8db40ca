//! [`FileSink`]: the MCAP sink on files, a new file when [`Rotation`] says so, every chunk
//! flush synced to the disk when asked.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use super::counters::Counters;
use super::mcap::{McapSink, Sink, SinkOptions, Tap};
use super::output;
use hydrobench_model::bench::key;

use crate::tare::Meter;
use crate::{Error, Result};
use hydrobench_can::decode::Decoder;
use hydrobench_can::frame::Frame;
use hydrobench_can::stand::Role;

/// A `Write + Seek` that counts the bytes it was given (for rotation by size); the
/// count is shared so that it can be read while the MCAP writer owns the writer.
#[derive(Debug)]
pub struct Counting<W> {
    inner: W,
    written: Arc<AtomicU64>,
}

impl<W> Counting<W> {
    /// Wraps `inner`.
    pub fn new(inner: W) -> Self {
        Counting {
            inner,
            written: Arc::new(AtomicU64::new(0)),
        }
    }
    /// A handle on the count of bytes written so far.
    pub fn written(&self) -> Arc<AtomicU64> {
        Arc::clone(&self.written)
    }
    /// The wrapped writer.
    pub fn into_inner(self) -> W {
        self.inner
    }
}

impl<W: Write> Write for Counting<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.written.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

impl<W: Seek> Seek for Counting<W> {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.inner.seek(pos)
    }
}

/// A file whose `flush` also syncs its data to the disk when `sync` is set.
#[derive(Debug)]
pub struct SyncFile {
    file: File,
    sync: bool,
}

impl Write for SyncFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        if self.sync {
            self.file.sync_data()
        } else {
            Ok(())
        }
    }
}

impl Seek for SyncFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.file.seek(pos)
    }
}

/// When to start a new file.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Rotation {
    /// After this many bytes.
    pub size_bytes: Option<u64>,
    /// After this much frame time \[ns\].
    pub duration_ns: Option<u64>,
}

/// The highest `{n}` a pattern is expanded to.
const MAX_RUN_NUMBER: u32 = 99_999;

/// The wall clock as Unix time \[ns\] (0 before 1970).
fn now_unix_ns() -> i128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i128)
}

/// The MCAP sink of one file.
type FileMcapSink = McapSink<Counting<BufWriter<SyncFile>>>;

/// A file sink that starts a new file when [`Rotation`] says so. Without rotation it
/// writes `out` itself; with rotation `stem-000.mcap`, `stem-001.mcap`, ... each a
/// complete recording (run metadata, attachments, its own counters).
pub struct FileSink {
    sink: Option<FileMcapSink>,
    decoder: Decoder,
    dbc: String,
    stand: String,
    run: BTreeMap<String, String>,
    opts: SinkOptions,
    rotation: Rotation,
    out: PathBuf,
    files: Vec<PathBuf>,
    file_start_ns: Option<u64>,
    written: Arc<AtomicU64>,
    totals: Counters,
    /// The tare being measured (until its window closes).
    tare: Option<Meter>,
    /// The `tare` record once measured (written into every later file of a rotation).
    tare_record: Option<BTreeMap<String, String>>,
    /// The channels of [`FileSink::add_json_channel`]: (id, topic, schema name, schema),
    /// added again to every later file of a rotation.
    json_channels: Vec<(u16, String, String, String)>,
}

impl FileSink {
    /// Creates the first file. `out` may be a pattern ([`output::Pattern`]: `{date}`,
    /// `{time}`, `{n}`); without [`SinkOptions::overwrite`] an existing `out`, or with
    /// rotation any existing `stem-NNN.mcap`, is refused ([`Error::Exists`]) and left as
    /// it was.
    pub fn create(
        out: &Path,
        decoder: Decoder,
        dbc: &str,
        stand: &str,
        run: &BTreeMap<String, String>,
        opts: SinkOptions,
        rotation: Rotation,
    ) -> Result<FileSink> {
        let mut s = FileSink {
            sink: None,
            decoder,
            dbc: dbc.to_owned(),
            stand: stand.to_owned(),
            run: run.clone(),
            opts,
            rotation,
            out: out.to_owned(),
            files: Vec::new(),
            file_start_ns: None,
            written: Arc::new(AtomicU64::new(0)),
            totals: Counters::default(),
            tare: None,
            tare_record: None,
            json_channels: Vec::new(),
        };
        let pattern = output::Pattern::parse(out);
        if !pattern.numbered() {
            s.out = pattern.expand(now_unix_ns(), 0);
            s.refuse_rotation_files()?;
            s.open_next(&[])?;
            return Ok(s);
        }
        // `{n}`: the lowest number whose files are free; creating the file is the claim,
        // so a second recorder started at the same moment takes the next number. A free
        // number overwrites nothing, so `overwrite` (`--force`) plays no part: with it the
        // first number would be truncated on every run.
        s.opts.overwrite = false;
        let now = now_unix_ns();
        for n in 1..=MAX_RUN_NUMBER {
            s.out = pattern.expand(now, n);
            if s.rotated() && output::existing_rotation(&s.out).is_some() {
                continue;
            }
            match s.open_next(&[]) {
                Err(Error::Exists { .. }) => continue,
                r => return r.map(|()| s),
            }
        }
        Err(Error::Recording(format!(
            "{}: numbers 1 to {MAX_RUN_NUMBER} are all taken",
            out.display()
        )))
    }

    fn rotated(&self) -> bool {
        self.rotation != Rotation::default()
    }

    /// With rotation and without `overwrite`, refuses an `out` whose rotation files exist.
    fn refuse_rotation_files(&self) -> Result<()> {
        if !self.rotated() || self.opts.overwrite {
            return Ok(());
        }
        match output::existing_rotation(&self.out) {
            Some(path) => Err(Error::Exists { path }),
            None => Ok(()),
        }
    }

    fn path_for(&self, n: usize) -> PathBuf {
        if self.rotated() {
            output::rotation_name(&self.out, n)
        } else {
            self.out.clone()
        }
    }

    fn open_next(&mut self, interfaces: &[String]) -> Result<()> {
        let path = self.path_for(self.files.len());
        let file = output::create(&path, self.opts.overwrite)?;
        let counting = Counting::new(BufWriter::new(SyncFile {
            file,
            sync: self.opts.fsync,
        }));
        self.written = counting.written();
        let mut sink = McapSink::new(
            counting,
            self.decoder.clone(),
            &self.dbc,
            &self.stand,
            &self.run,
            self.opts,
        )?;
        if let Some(t) = &self.tare_record {
            sink.write_metadata(key::TARE_RECORD, t)?;
        }
        // before the interfaces, as in the first file: the same ids in every file
        for (id, topic, schema_name, schema) in &self.json_channels {
            let again = sink.add_json_channel(topic, schema_name, schema)?;
            if again != *id {
                return Err(Error::Recording(format!(
                    "channel {topic}: id {again} in {}, {id} in the first file",
                    path.display()
                )));
            }
        }
        for name in interfaces {
            sink.add_interface(name)?;
        }
        self.sink = Some(sink);
        self.files.push(path);
        self.file_start_ns = None;
        Ok(())
    }

    fn sink(&mut self) -> Result<&mut FileMcapSink> {
        self.sink
            .as_mut()
            .ok_or_else(|| Error::Recording("sink used after an error closed it".into()))
    }

    /// Sends every message written from now on to `tap` too (across rotations).
    pub fn set_tap(&mut self, tap: Box<dyn Tap>) -> Result<()> {
        self.sink()?.set_tap(tap);
        Ok(())
    }

    /// Adds a JSON channel of the recorder's own (see [`McapSink::add_json_channel`]) to
    /// this file and to every later one of a rotation, with the same id in each; call it
    /// before the first interface.
    pub fn add_json_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
    ) -> Result<u16> {
        let id = self.sink()?.add_json_channel(topic, schema_name, schema)?;
        self.json_channels
            .push((id, topic.into(), schema_name.into(), schema.into()));
        Ok(id)
    }

    /// One message on a channel of [`FileSink::add_json_channel`] (into the current file).
    pub fn write_json(&mut self, channel: u16, t_ns: u64, data: &[u8]) -> Result<()> {
        self.sink()?.write_json(channel, t_ns, data)
    }

    /// Adds `extra` to the current file's `acquisition` record (see
    /// [`McapSink::add_acquisition`]).
    pub fn add_acquisition(&mut self, extra: BTreeMap<String, String>) -> Result<()> {
        self.sink()?.add_acquisition(extra);
        Ok(())
    }

    /// Measures `tare` over the first frames (see [`crate::tare`]): when its window closes
    /// the `tare` record is written (into this file and every later one of a rotation); a
    /// refused tare (at the frame that closes the window, or at [`FileSink::finish`] when
    /// the recording ends inside it) closes the file and **removes** every file written,
    /// since a recording that was to be tared and is not would be analysed with its zero
    /// errors in it; the error ([`Error::Tare`]) says so.
    pub fn set_tare(&mut self, tare: Meter) {
        self.tare = Some(tare);
    }

    /// Closes the current file, removes every file written, and returns the refusal with
    /// what happened to them.
    fn refuse_tare(&mut self, e: Error) -> Error {
        let closed = self.close_current();
        let files = std::mem::take(&mut self.files);
        let mut removed = Vec::new();
        for f in &files {
            if std::fs::remove_file(f).is_ok() {
                removed.push(f.display().to_string());
            }
        }
        let reason = match e {
            Error::Tare(r) => r,
            other => other.to_string(),
        };
        let closed = match closed {
            Ok(()) => String::new(),
            Err(c) => format!(" (closing it failed too: {c})"),
        };
        Error::Tare(format!(
            "{reason}; nothing is kept: {} removed{closed}",
            if removed.is_empty() {
                "no file".to_owned()
            } else {
                removed.join(", ")
            }
        ))
    }

    /// Decides the tare once the frame at `t_ns` is past its window.
    fn close_tare_window(&mut self, t_ns: u64) -> Result<()> {
        let Some(meter) = self.tare.as_ref().filter(|m| m.closes_at(t_ns)) else {
            return Ok(());
        };
        let decided = meter.decide(true);
        self.tare = None;
        match decided {
            Ok(tare) => {
                let record = tare.metadata();
                self.sink()?.write_metadata(key::TARE_RECORD, &record)?;
                self.tare_record = Some(record);
                Ok(())
            }
            Err(e) => Err(self.refuse_tare(e)),
        }
    }

    /// The output name: `out` with its pattern expanded (with rotation, the files are
    /// `stem-NNN.mcap` beside it).
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// Counters of the current file.
    pub fn counters(&self) -> Option<&Counters> {
        self.sink.as_ref().map(|s| s.counters())
    }

    /// The latest valid value of a role.
    pub fn latest(&self, role: Role) -> Option<f64> {
        self.sink.as_ref().and_then(|s| s.latest(role))
    }

    fn close_current(&mut self) -> Result<()> {
        if let Some(sink) = self.sink.take() {
            self.totals.add(sink.counters());
            let w = sink.finish()?;
            let file = w.into_inner().into_inner().map_err(|e| e.into_error())?;
            file.file.sync_all()?;
        }
        Ok(())
    }

    /// Writes `event` on the current file's `/events` (the trigger's markers).
    pub fn write_event(&mut self, t_ns: u64, event: &serde_json::Value) -> Result<()> {
        self.sink()?.write_event(t_ns, event)
    }

    /// Writes a metadata record into the current file now (the trigger's record).
    pub fn write_metadata(&mut self, name: &str, record: &BTreeMap<String, String>) -> Result<()> {
        self.sink()?.write_metadata(name, record)
    }

    /// Closes the current file (complete, indexed) and starts the next one now (SIGHUP),
    /// named as a rotation names it (`stem-NNN.mcap`, also without `--rotate-*`).
    pub fn start_next_file(&mut self) -> Result<()> {
        let interfaces = self.sink()?.interfaces().to_vec();
        let tap = self.sink()?.take_tap();
        self.close_current()?;
        if !self.rotated() {
            // the next names are stem-001.mcap, ...: none may exist
            self.rotation.duration_ns = Some(u64::MAX);
        }
        self.open_next(&interfaces)?;
        if let Some(tap) = tap {
            self.sink()?.set_tap(tap);
        }
        Ok(())
    }

    /// Finishes the current file; returns the files written and the summed counters (a
    /// tare whose window has not closed is refused: see [`FileSink::set_tare`]).
    pub fn finish(mut self) -> Result<(Vec<PathBuf>, Counters)> {
        if let Some(meter) = self.tare.take() {
            let e = meter
                .decide(false)
                .err()
                .unwrap_or_else(|| Error::Tare("the tare window did not close".into()));
            return Err(self.refuse_tare(e));
        }
        self.close_current()?;
        Ok((self.files, self.totals))
    }
}

impl Sink for FileSink {
    fn interface(&mut self, iface: u16, name: &str) -> Result<()> {
        self.sink()?.interface(iface, name)
    }

    /// Writes a frame, rotating first when due.
    fn frame(&mut self, frame: &Frame) -> Result<()> {
        self.close_tare_window(frame.t_ns)?;
        let start = *self.file_start_ns.get_or_insert(frame.t_ns);
        let rotate_time = self
            .rotation
            .duration_ns
            .is_some_and(|d| frame.t_ns.saturating_sub(start) >= d);
        let size = self.written.load(Ordering::Relaxed);
        let rotate_size = self.rotation.size_bytes.is_some_and(|b| size >= b);
        if rotate_time || rotate_size {
            let interfaces = self.sink()?.interfaces().to_vec();
            let tap = self.sink()?.take_tap();
            self.close_current()?;
            self.open_next(&interfaces)?;
            if let Some(tap) = tap {
                self.sink()?.set_tap(tap);
            }
            self.file_start_ns = Some(frame.t_ns);
        }
        let sink = self
            .sink
            .as_mut()
            .ok_or_else(|| Error::Recording("sink used after an error closed it".into()))?;
        sink.write_frame(frame)?;
        if let Some(meter) = self.tare.as_mut() {
            meter.push(frame.t_ns, sink.samples());
        }
        Ok(())
    }

    fn drop_report(&mut self, t_ns: u64, iface: u16, dropped: u32, total: u32) -> Result<()> {
        self.sink()?.write_drop(t_ns, iface, dropped, total)
    }

    fn notice(&mut self, t_ns: u64, iface: u16, message: &str) -> Result<()> {
        self.sink()?.write_notice(t_ns, iface, message)
    }

    fn bad_line(&mut self) -> Result<()> {
        self.sink()?.count_bad_line();
        Ok(())
    }

    fn idle(&mut self) -> Result<()> {
        self.sink()?.tick()
    }
}

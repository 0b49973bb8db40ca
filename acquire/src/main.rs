//! `hydrobench-acquire`: record the stand's CAN bus into MCAP, import/export candump
//! logs, inspect and recover recordings. Thin: the work is in the library.

use std::collections::BTreeMap;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand, ValueEnum};
use hydrobench_acquire::candump::{export_format, write_frame};
use hydrobench_acquire::decode::Decoder;
use hydrobench_acquire::reader::{EventKind, Recording};
use hydrobench_acquire::sink::{FileSink, Rotation, SinkOptions};
use hydrobench_acquire::source::{
    CandumpSource, SocketCanOptions, SocketCanSource, Source, SourceEvent,
};
use hydrobench_acquire::stand::{Role, StandConfig};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// CAN acquisition for the hydrobench test stand.
#[derive(Parser)]
#[command(name = "hydrobench-acquire", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Record live SocketCAN interfaces into an MCAP file (SIGINT/SIGTERM finish the file).
    Record(RecordArgs),
    /// Convert a candump -l log (file or - for stdin) into an MCAP recording.
    Import(ImportArgs),
    /// Write a recording's raw frames as a candump -l log (replayable with canplayer).
    Export(ExportArgs),
    /// Show channels, counts, time span, metadata and counters of a recording.
    Info(InfoArgs),
    /// Rewrite a damaged or unfinished recording as a valid indexed file.
    Recover(RecoverArgs),
}

#[derive(Clone, Copy, ValueEnum)]
enum OnOff {
    On,
    Off,
}

/// Stand description and run metadata shared by record and import.
#[derive(Args)]
struct RunArgs {
    /// Output MCAP file.
    #[arg(long)]
    out: PathBuf,
    /// DBC file (default: the repository's data/stand.dbc, built in).
    #[arg(long)]
    dbc: Option<PathBuf>,
    /// Stand role mapping (default: the repository's data/stand.toml, built in).
    #[arg(long)]
    stand: Option<PathBuf>,
    /// Who ran the test.
    #[arg(long)]
    operator: Option<String>,
    /// Accumulator configuration of the run.
    #[arg(long, value_enum)]
    accumulator: Option<OnOff>,
    /// Load on the boom [kg].
    #[arg(long)]
    load_kg: Option<f64>,
    /// Oil temperature at the start [degC].
    #[arg(long)]
    t_oil_c: Option<f64>,
    /// Free text.
    #[arg(long)]
    notes: Option<String>,
    /// Extra run metadata, repeatable.
    #[arg(long = "meta", value_name = "KEY=VALUE")]
    meta: Vec<String>,
    /// Close and flush chunks at least this often [ms] (frame time and wall time).
    #[arg(long, default_value_t = 500)]
    flush_ms: u64,
    /// Start a new file after this size (bytes, or with K/M/G suffix).
    #[arg(long)]
    rotate_size: Option<String>,
    /// Start a new file after this much time (seconds, or with s/m/h suffix).
    #[arg(long)]
    rotate_duration: Option<String>,
}

#[derive(Args)]
struct RecordArgs {
    /// SocketCAN interface, repeatable (--iface can0 --iface can1).
    #[arg(long = "iface", required = true)]
    ifaces: Vec<String>,
    /// Socket receive buffer (SO_RCVBUF) [bytes].
    #[arg(long)]
    rcvbuf: Option<usize>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Args)]
struct ImportArgs {
    /// candump -l log, or - for standard input.
    input: String,
    /// Count and report malformed lines instead of stopping at the first.
    #[arg(long)]
    skip_bad: bool,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Args)]
struct ExportArgs {
    /// Recording.
    input: PathBuf,
    /// Output candump log.
    #[arg(long)]
    candump: PathBuf,
}

#[derive(Args)]
struct InfoArgs {
    /// Recording.
    input: PathBuf,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct RecoverArgs {
    /// Damaged recording.
    input: PathBuf,
    /// Output file.
    #[arg(long)]
    out: PathBuf,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Record(a) => record(a),
        Command::Import(a) => import(a),
        Command::Export(a) => export(a),
        Command::Info(a) => info(a),
        Command::Recover(a) => recover(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn read_text(path: &Option<PathBuf>, default: &str) -> Result<String> {
    match path {
        Some(p) => std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display())),
        None => Ok(default.to_owned()),
    }
}

fn parse_size(text: &str) -> Result<u64> {
    let t = text.trim();
    let (num, mult) = match t.chars().last() {
        Some('K' | 'k') => (&t[..t.len() - 1], 1u64 << 10),
        Some('M' | 'm') => (&t[..t.len() - 1], 1 << 20),
        Some('G' | 'g') => (&t[..t.len() - 1], 1 << 30),
        _ => (t, 1),
    };
    let n: u64 = num
        .parse()
        .with_context(|| format!("--rotate-size {text:?}: expected bytes, e.g. 500M"))?;
    Ok(n * mult)
}

fn parse_duration_ns(text: &str) -> Result<u64> {
    let t = text.trim();
    let (num, mult) = match t.chars().last() {
        Some('s') => (&t[..t.len() - 1], 1.0),
        Some('m') => (&t[..t.len() - 1], 60.0),
        Some('h') => (&t[..t.len() - 1], 3600.0),
        _ => (t, 1.0),
    };
    let n: f64 = num
        .parse()
        .with_context(|| format!("--rotate-duration {text:?}: expected seconds, e.g. 10m"))?;
    if n.is_nan() || n <= 0.0 {
        bail!("--rotate-duration {text:?}: must be positive");
    }
    Ok((n * mult * 1e9) as u64)
}

struct Prepared {
    sink: FileSink,
    out: PathBuf,
}

fn prepare(run: &RunArgs, source: &str, fsync: bool) -> Result<Prepared> {
    let dbc = read_text(&run.dbc, hydrobench_acquire::STAND_DBC)?;
    let stand_text = read_text(&run.stand, hydrobench_acquire::STAND_TOML)?;
    let stand = StandConfig::from_toml_str(&stand_text).with_context(|| {
        format!(
            "stand file {}",
            run.stand
                .as_ref()
                .map_or("(built in)".into(), |p| p.display().to_string())
        )
    })?;
    let decoder = Decoder::new(&dbc, &stand).with_context(|| {
        format!(
            "DBC {}",
            run.dbc
                .as_ref()
                .map_or("(built in)".into(), |p| p.display().to_string())
        )
    })?;
    let mut meta = BTreeMap::new();
    meta.insert("stand".to_owned(), stand.name.clone());
    meta.insert("source".to_owned(), source.to_owned());
    meta.insert(
        "tool".to_owned(),
        concat!("hydrobench-acquire ", env!("CARGO_PKG_VERSION")).to_owned(),
    );
    let started = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    meta.insert("started_unix_ns".to_owned(), started.to_string());
    let opt = |m: &mut BTreeMap<String, String>, k: &str, v: Option<String>| {
        if let Some(v) = v {
            m.insert(k.to_owned(), v);
        }
    };
    opt(&mut meta, "operator", run.operator.clone());
    opt(
        &mut meta,
        "accumulator",
        run.accumulator.map(|a| match a {
            OnOff::On => "on".to_owned(),
            OnOff::Off => "off".to_owned(),
        }),
    );
    opt(&mut meta, "load_kg", run.load_kg.map(|v| v.to_string()));
    opt(&mut meta, "t_oil_c", run.t_oil_c.map(|v| v.to_string()));
    opt(&mut meta, "notes", run.notes.clone());
    for kv in &run.meta {
        let (k, v) = kv
            .split_once('=')
            .with_context(|| format!("--meta {kv:?}: expected KEY=VALUE"))?;
        if k.is_empty() {
            bail!("--meta {kv:?}: empty key");
        }
        meta.insert(k.to_owned(), v.to_owned());
    }
    if run.flush_ms == 0 {
        bail!("--flush-ms must be at least 1");
    }
    let opts = SinkOptions {
        flush_ns: run.flush_ms * 1_000_000,
        fsync,
        ..SinkOptions::default()
    };
    let rotation = Rotation {
        size_bytes: run.rotate_size.as_deref().map(parse_size).transpose()?,
        duration_ns: run
            .rotate_duration
            .as_deref()
            .map(parse_duration_ns)
            .transpose()?,
    };
    let sink = FileSink::create(&run.out, decoder, &dbc, &stand_text, &meta, opts, rotation)
        .with_context(|| format!("creating {}", run.out.display()))?;
    Ok(Prepared {
        sink,
        out: run.out.clone(),
    })
}

fn progress(style: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    if let Ok(s) = ProgressStyle::with_template(style) {
        bar.set_style(s);
    }
    bar
}

struct Outcome {
    bad_lines: Vec<(u64, String)>,
    stopped: bool,
}

/// Moves events from `source` into `sink` until the end, a stop request or an error.
fn pump<S: Source>(
    source: &mut S,
    sink: &mut FileSink,
    stop: &AtomicBool,
    bar: &ProgressBar,
    bytes: fn(&S) -> u64,
    live: bool,
) -> Result<Outcome> {
    let mut out = Outcome {
        bad_lines: Vec::new(),
        stopped: false,
    };
    let mut last_draw = Instant::now();
    let (mut frames, mut frames_at_draw) = (0u64, 0u64);
    loop {
        if stop.load(Ordering::Relaxed) {
            out.stopped = true;
            return Ok(out);
        }
        let Some(event) = source.next_event()? else {
            return Ok(out);
        };
        match event {
            SourceEvent::Interface { iface, name } => {
                let got = sink.add_interface(&name)?;
                if got != iface {
                    bail!("interface {name}: source index {iface}, sink index {got}");
                }
            }
            SourceEvent::Frame(f) => {
                sink.write_frame(&f)?;
                frames += 1;
            }
            SourceEvent::Drop {
                t_ns,
                iface,
                dropped,
                total,
            } => {
                sink.write_drop(t_ns, iface, dropped, total)?;
                if live {
                    bar.suspend(|| {
                        eprintln!("warning: kernel dropped {dropped} frames (total {total})")
                    });
                }
            }
            SourceEvent::BadLine { line, reason } => {
                sink.count_bad_line()?;
                if out.bad_lines.len() < 1000 {
                    out.bad_lines.push((line, reason));
                }
            }
            SourceEvent::Notice {
                t_ns,
                iface,
                message,
            } => {
                bar.suspend(|| eprintln!("notice: {message}"));
                sink.write_notice(t_ns, iface, &message)?;
            }
            SourceEvent::Idle => sink.tick()?,
        }
        if frames & 0x3FF == 0 || live {
            let dt = last_draw.elapsed();
            if dt >= Duration::from_millis(200) {
                let rate = (frames - frames_at_draw) as f64 / dt.as_secs_f64();
                frames_at_draw = frames;
                last_draw = Instant::now();
                let c = sink.counters();
                let drops: u64 = c.map_or(0, |c| c.kernel_drops.iter().sum());
                let errs = c.map_or(0, |c| c.error_frames);
                let mut msg =
                    format!("{frames} frames, {rate:.0}/s, drops {drops}, error frames {errs}");
                if live {
                    for r in [Role::PPiston, Role::PRod, Role::PAccumulator, Role::PPump] {
                        if let Some(v) = sink.latest(r) {
                            msg.push_str(&format!(", {} {v:.3} MPa", r.key()));
                        }
                    }
                }
                bar.set_message(msg);
                bar.set_position(bytes(source));
            }
        }
    }
}

fn stop_flag() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .context("installing the signal handler")?;
    }
    Ok(stop)
}

fn report(files: &[PathBuf], counters: &hydrobench_acquire::sink::Counters) {
    let names: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
    eprintln!(
        "wrote {}: {} frames, {} kernel drops, {} error frames ({} bus-off), {} unknown-id frames, values: {} valid, {} error, {} not available, {} out of range",
        names.join(", "),
        counters.frames(),
        counters.kernel_drops.iter().sum::<u64>(),
        counters.error_frames,
        counters.bus_off,
        counters.unknown_id_frames,
        counters.values[0],
        counters.values[1],
        counters.values[2],
        counters.values[3]
    );
}

fn record(a: RecordArgs) -> Result<ExitCode> {
    let mut source = SocketCanSource::open(
        &a.ifaces,
        SocketCanOptions {
            rcvbuf: a.rcvbuf,
            idle_ms: None,
        },
    )?;
    let stop = stop_flag()?;
    let Prepared { mut sink, out } =
        prepare(&a.run, &format!("socketcan:{}", a.ifaces.join(",")), true)?;
    eprintln!(
        "recording {} into {} (Ctrl-C to stop)",
        a.ifaces.join(", "),
        out.display()
    );
    let bar = progress("{spinner} {elapsed_precise} {msg}");
    let result = pump(&mut source, &mut sink, &stop, &bar, |_| 0, true);
    bar.finish_and_clear();
    let (files, counters) = sink
        .finish()
        .with_context(|| format!("finishing {}", out.display()))?;
    result.with_context(|| {
        format!(
            "recording into {} (what was received so far is kept)",
            out.display()
        )
    })?;
    report(&files, &counters);
    Ok(ExitCode::SUCCESS)
}

fn import(a: ImportArgs) -> Result<ExitCode> {
    let mut source = CandumpSource::open(&a.input, a.skip_bad)?;
    let stop = stop_flag()?;
    let Prepared { mut sink, out } = prepare(&a.run, &format!("candump:{}", a.input), false)?;
    let total = if a.input == "-" {
        0
    } else {
        std::fs::metadata(&a.input).map_or(0, |m| m.len())
    };
    let bar = progress("{bar:30} {bytes}/{total_bytes} {msg}");
    bar.set_length(total);
    let result = pump(
        &mut source,
        &mut sink,
        &stop,
        &bar,
        |s| s.bytes_read(),
        false,
    );
    bar.finish_and_clear();
    match result {
        Ok(outcome) => {
            let (files, counters) = sink
                .finish()
                .with_context(|| format!("finishing {}", out.display()))?;
            for (line, reason) in outcome.bad_lines.iter().take(10) {
                eprintln!("skipped line {line}: {reason}");
            }
            if counters.bad_lines > 0 {
                eprintln!(
                    "warning: {} malformed lines skipped (counted as bad_lines_skipped)",
                    counters.bad_lines
                );
            }
            if outcome.stopped {
                eprintln!("interrupted: the file holds what was imported so far");
            }
            report(&files, &counters);
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            let kept = sink.counters().map_or(0, |c| c.frames());
            match sink.finish() {
                Ok(_) => Err(e.context(format!(
                    "importing {} ({kept} frames before the error are kept in {})",
                    a.input,
                    out.display()
                ))),
                Err(e2) => Err(e.context(format!(
                    "importing {} into {} (finishing the file also failed: {e2})",
                    a.input,
                    out.display()
                ))),
            }
        }
    }
}

fn export(a: ExportArgs) -> Result<ExitCode> {
    let rec = Recording::open(&a.input)?;
    if let Some(d) = &rec.damage {
        eprintln!("warning: {}: {d}", a.input.display());
    }
    let file = std::fs::File::create(&a.candump)
        .with_context(|| format!("creating {}", a.candump.display()))?;
    let mut w = BufWriter::new(file);
    let width = rec.interfaces.iter().map(|s| s.len()).max().unwrap_or(0);
    let mut buf = Vec::with_capacity(1 << 16);
    let mut events = rec.events.iter().peekable();
    let name = |i: u16| {
        rec.interfaces
            .get(usize::from(i))
            .map_or("?", |s| s.as_str())
    };
    let drop_line = |buf: &mut Vec<u8>, e: &hydrobench_acquire::reader::Event| {
        let EventKind::Drop { dropped, total } = e.kind;
        let line = hydrobench_acquire::candump::Line::DropCount {
            dropped,
            iface: name(e.iface),
            total,
        };
        hydrobench_acquire::candump::write_line(buf, &line);
    };
    for f in &rec.frames {
        while let Some(e) = events.next_if(|e| e.t_ns < f.t_ns) {
            drop_line(&mut buf, e);
        }
        let iface = name(f.iface);
        write_frame(&mut buf, iface, f, export_format(f.t_ns, iface, width));
        if buf.len() > 1 << 15 {
            w.write_all(&buf)
                .with_context(|| format!("writing {}", a.candump.display()))?;
            buf.clear();
        }
    }
    for e in events {
        drop_line(&mut buf, e);
    }
    w.write_all(&buf)
        .and_then(|()| w.flush())
        .with_context(|| format!("writing {}", a.candump.display()))?;
    eprintln!(
        "wrote {} frames to {}",
        rec.frames.len(),
        a.candump.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn info(a: InfoArgs) -> Result<ExitCode> {
    let rec = Recording::open(&a.input)?;
    let span = rec
        .frames
        .first()
        .zip(rec.frames.last())
        .map(|(f, l)| (f.t_ns, l.t_ns));
    let counters: BTreeMap<String, serde_json::Value> = rec
        .metadata
        .get("acquisition")
        .map(|m| {
            m.iter()
                .map(|(k, v)| {
                    let j = v
                        .parse::<u64>()
                        .map(serde_json::Value::from)
                        .unwrap_or_else(|_| v.clone().into());
                    (k.clone(), j)
                })
                .collect()
        })
        .unwrap_or_default();
    if a.json {
        let j = serde_json::json!({
            "file": a.input.display().to_string(),
            "damage": rec.damage,
            "message_count": rec.message_count,
            "frames": rec.frames.len(),
            "interfaces": rec.interfaces,
            "channels": rec.channels.iter().map(|c| serde_json::json!({
                "id": c.id, "topic": c.topic, "message_encoding": c.message_encoding,
                "schema": c.schema_name, "messages": c.messages})).collect::<Vec<_>>(),
            "span": span.map(|(a, b)| serde_json::json!({"first_ns": a, "last_ns": b, "duration_s": (b - a) as f64 / 1e9})),
            "counters": counters,
            "metadata": rec.metadata,
            "attachments": rec.attachments.iter().map(|x| serde_json::json!({
                "name": x.name, "media_type": x.media_type, "bytes": x.data.len()})).collect::<Vec<_>>(),
        });
        return print_out(&format!("{}\n", serde_json::to_string_pretty(&j)?));
    }
    let mut o = String::new();
    use std::fmt::Write as _;
    let _ = writeln!(
        o,
        "{}: {} messages, {} frames on {}",
        a.input.display(),
        rec.message_count,
        rec.frames.len(),
        rec.interfaces.join(", ")
    );
    match &rec.damage {
        Some(d) => {
            let _ = writeln!(o, "DAMAGED: {d}");
        }
        None => {
            let _ = writeln!(o, "intact (indexed)");
        }
    }
    if let Some((s, e)) = span {
        let _ = writeln!(
            o,
            "time span: {:.6} s .. {:.6} s ({:.3} s)",
            s as f64 / 1e9,
            e as f64 / 1e9,
            (e - s) as f64 / 1e9
        );
    }
    let _ = writeln!(o, "channels:");
    for c in &rec.channels {
        let _ = writeln!(
            o,
            "  {:5} {:28} {:22} {:>10}",
            c.id, c.topic, c.message_encoding, c.messages
        );
    }
    for (name, m) in &rec.metadata {
        let _ = writeln!(o, "metadata {name}:");
        for (k, v) in m {
            let _ = writeln!(o, "  {k} = {v}");
        }
    }
    for x in &rec.attachments {
        let _ = writeln!(
            o,
            "attachment {} ({}, {} bytes)",
            x.name,
            x.media_type,
            x.data.len()
        );
    }
    print_out(&o)
}

/// Writes to stdout; a closed pipe (`info | head`) is not an error.
fn print_out(text: &str) -> Result<ExitCode> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e).context("writing to stdout"),
        _ => Ok(ExitCode::SUCCESS),
    }
}

fn recover(a: RecoverArgs) -> Result<ExitCode> {
    let bytes =
        std::fs::read(&a.input).with_context(|| format!("reading {}", a.input.display()))?;
    if same_file(&a.input, &a.out) {
        bail!(
            "--out {} is the input file; write the recovered copy elsewhere",
            a.out.display()
        );
    }
    let file =
        std::fs::File::create(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let (report, w) = hydrobench_acquire::recover::recover(&bytes, BufWriter::new(file))
        .with_context(|| format!("recovering {} into {}", a.input.display(), a.out.display()))?;
    w.into_inner()
        .map_err(|e| e.into_error())
        .and_then(|f| f.sync_all())
        .with_context(|| format!("writing {}", a.out.display()))?;
    eprintln!(
        "recovered {} messages, {} attachments, {} metadata records into {}; damage: {}",
        report.messages,
        report.attachments,
        report.metadata,
        a.out.display(),
        report.damage.as_deref().unwrap_or("none")
    );
    Ok(ExitCode::SUCCESS)
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

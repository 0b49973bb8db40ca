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
use clap::{ArgGroup, Args, Parser, Subcommand, ValueEnum};
use hydrobench_acquire::candump::{export_format, write_frame};
use hydrobench_acquire::decode::Decoder;
use hydrobench_acquire::encode::Marker;
use hydrobench_acquire::pipeline::{self, Outcome, Report};
use hydrobench_acquire::reader::{EventKind, Recording};
use hydrobench_acquire::sink::{FileSink, Rotation, SinkOptions};
use hydrobench_acquire::source::socketcan::SocketCanSender;
use hydrobench_acquire::source::{
    CandumpSource, SocketCanOptions, SocketCanSource, Source, SourceEvent, VirtualStand,
    VirtualStandOptions,
};
use hydrobench_acquire::stand::{Role, StandConfig};
use hydrobench_acquire::virtual_stand::{self, InjectedFault};
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{Kind, Scenario, SolverChoice};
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
    /// Virtual stand: simulate the bench series and send the frames a real stand would
    /// send (DBC rates, noise, quantisation) into an MCAP file (the same decode path as
    /// record/import), a candump log, or onto a SocketCAN interface (in real time).
    Sim(SimArgs),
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
#[command(group(ArgGroup::new("target").required(true).args(["out", "candump", "iface"])))]
struct SimArgs {
    /// Run the stand with or without the energy-recovering accumulator.
    #[arg(long, value_enum, default_value = "on")]
    accumulator: OnOff,
    /// Number of bench cycles (default: the scenario's; loads repeat when more).
    #[arg(long)]
    cycles: Option<usize>,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Model parameter file (default: data/params/lv184a10.toml, built in).
    #[arg(long)]
    params: Option<PathBuf>,
    /// Scenario file (default: data/scenarios/bench-series.toml, built in).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Write an MCAP recording (decoded in-process, as record/import do).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write a candump -l log (replayable with canplayer).
    #[arg(long)]
    candump: Option<PathBuf>,
    /// Send onto this SocketCAN interface, paced in real time.
    #[arg(long)]
    iface: Option<String>,
    /// Pace the frames in real time (always on with --iface).
    #[arg(long)]
    realtime: bool,
    /// Time of the run's start [s since the Unix epoch, up to 6 decimals] (default: now).
    #[arg(long)]
    start: Option<f64>,
    /// Interface name written into the MCAP file or candump log.
    #[arg(long, default_value = "can0")]
    iface_name: String,
    /// Pressure noise, standard deviation [MPa].
    #[arg(long, default_value_t = 0.02)]
    noise_mpa: f64,
    /// Angle noise, standard deviation [deg].
    #[arg(long, default_value_t = 0.05)]
    noise_deg: f64,
    /// Inject a sensor fault, repeatable: ROLE:FROM..TO[:error|na] (seconds of run time;
    /// e.g. p_piston:10..12:error). The signal sends the J1939 marker, the transducer's OK
    /// bit and fault flag follow.
    #[arg(long = "fault", value_name = "ROLE:FROM..TO[:error|na]")]
    faults: Vec<String>,
    /// DBC file (default: the repository's data/stand.dbc, built in).
    #[arg(long)]
    dbc: Option<PathBuf>,
    /// Stand role mapping (default: the repository's data/stand.toml, built in).
    #[arg(long)]
    stand: Option<PathBuf>,
    /// Who ran the test.
    #[arg(long)]
    operator: Option<String>,
    /// Free text.
    #[arg(long)]
    notes: Option<String>,
    /// Extra run metadata, repeatable.
    #[arg(long = "meta", value_name = "KEY=VALUE")]
    meta: Vec<String>,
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
        Command::Sim(a) => sim(a),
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

/// The DBC and stand texts (files or the built-in ones), parsed.
struct StandFiles {
    dbc: String,
    stand_text: String,
    stand: StandConfig,
    decoder: Decoder,
}

fn load_stand(dbc: &Option<PathBuf>, stand: &Option<PathBuf>) -> Result<StandFiles> {
    let name = |p: &Option<PathBuf>| {
        p.as_ref()
            .map_or("(built in)".into(), |p| p.display().to_string())
    };
    let dbc_text = read_text(dbc, hydrobench_acquire::STAND_DBC)?;
    let stand_text = read_text(stand, hydrobench_acquire::STAND_TOML)?;
    let config = StandConfig::from_toml_str(&stand_text)
        .with_context(|| format!("stand file {}", name(stand)))?;
    let decoder = Decoder::new(&dbc_text, &config).with_context(|| format!("DBC {}", name(dbc)))?;
    Ok(StandFiles {
        dbc: dbc_text,
        stand_text,
        stand: config,
        decoder,
    })
}

/// The `run` metadata every command writes: stand, source, tool, start, operator, notes.
fn run_meta(
    stand: &StandConfig,
    source: &str,
    operator: &Option<String>,
    notes: &Option<String>,
) -> BTreeMap<String, String> {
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
    if let Some(v) = operator {
        meta.insert("operator".to_owned(), v.clone());
    }
    if let Some(v) = notes {
        meta.insert("notes".to_owned(), v.clone());
    }
    meta
}

/// Adds the `--meta KEY=VALUE` pairs (they override what is there).
fn apply_meta_pairs(meta: &mut BTreeMap<String, String>, pairs: &[String]) -> Result<()> {
    for kv in pairs {
        let (k, v) = kv
            .split_once('=')
            .with_context(|| format!("--meta {kv:?}: expected KEY=VALUE"))?;
        if k.is_empty() {
            bail!("--meta {kv:?}: empty key");
        }
        meta.insert(k.to_owned(), v.to_owned());
    }
    Ok(())
}

fn prepare(run: &RunArgs, source: &str, fsync: bool) -> Result<Prepared> {
    let files = load_stand(&run.dbc, &run.stand)?;
    let mut meta = run_meta(&files.stand, source, &run.operator, &run.notes);
    let opt = |m: &mut BTreeMap<String, String>, k: &str, v: Option<String>| {
        if let Some(v) = v {
            m.insert(k.to_owned(), v);
        }
    };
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
    apply_meta_pairs(&mut meta, &run.meta)?;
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
    let sink = FileSink::create(
        &run.out,
        files.decoder,
        &files.dbc,
        &files.stand_text,
        &meta,
        opts,
        rotation,
    )
    // The sink's errors name the file it creates (with --rotate-* not `run.out`).
    .context("starting the recording")?;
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

/// Runs [`pipeline::pump`] (the one source -> sink loop) with a progress display.
fn drive(
    source: &mut dyn Source,
    sink: &mut FileSink,
    stop: &AtomicBool,
    bar: &ProgressBar,
    live: bool,
) -> Result<Outcome> {
    let outcome = pipeline::pump(source, sink, stop, &mut |r| match r {
        Report::Progress {
            frames,
            rate,
            position,
            sink,
        } => {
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
            bar.set_position(position);
        }
        Report::Drop { dropped, total } => {
            if live {
                bar.suspend(|| {
                    eprintln!("warning: kernel dropped {dropped} frames (total {total})")
                });
            }
        }
        Report::Notice(message) => bar.suspend(|| eprintln!("notice: {message}")),
    })?;
    Ok(outcome)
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
    let result = drive(&mut source, &mut sink, &stop, &bar, true);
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
    let result = drive(&mut source, &mut sink, &stop, &bar, false);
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

fn parse_fault(text: &str) -> Result<InjectedFault> {
    let bad = |why: &str| {
        anyhow::anyhow!(
            "--fault {text:?}: {why} (expected ROLE:FROM..TO[:error|na], e.g. p_piston:10..12:error)"
        )
    };
    let mut parts = text.split(':');
    let role_key = parts.next().unwrap_or_default();
    let role = Role::from_key(role_key).ok_or_else(|| {
        let known: Vec<&str> = Role::ALL.iter().map(|r| r.key()).collect();
        bad(&format!(
            "unknown role {role_key:?}, known: {}",
            known.join(", ")
        ))
    })?;
    let (from, to) = parts
        .next()
        .and_then(|r| r.split_once(".."))
        .ok_or_else(|| bad("no FROM..TO"))?;
    let num = |x: &str| {
        x.trim()
            .parse::<f64>()
            .map_err(|_| bad(&format!("{x:?} is not a number of seconds")))
    };
    let (from_s, to_s) = (num(from)?, num(to)?);
    let marker = match parts.next() {
        None | Some("error") => Marker::Error,
        Some("na") => Marker::NotAvailable,
        Some(m) => return Err(bad(&format!("marker {m:?}, expected error or na"))),
    };
    if parts.next().is_some() {
        return Err(bad("too many fields"));
    }
    Ok(InjectedFault {
        role,
        from_s,
        to_s,
        marker,
    })
}

/// The scenario with `cycles` bench cycles (loads repeat in order when there are more).
fn with_cycles(mut scenario: Scenario, cycles: Option<usize>) -> Result<Scenario> {
    let Some(n) = cycles else {
        return Ok(scenario);
    };
    if n == 0 {
        bail!("--cycles 0: at least one cycle");
    }
    if scenario.kind != Kind::BenchSeries {
        bail!(
            "--cycles {n}: scenario {} is a single lift, not a bench series",
            scenario.name
        );
    }
    let loads = scenario.loads_kg.clone();
    scenario.cycles = n;
    scenario.loads_kg = (0..n).map(|i| loads[i % loads.len()]).collect();
    Ok(scenario)
}

fn sim(a: SimArgs) -> Result<ExitCode> {
    let files = load_stand(&a.dbc, &a.stand)?;
    let params = match &a.params {
        Some(p) => Params::load(p).with_context(|| format!("parameters {}", p.display()))?,
        None => Params::lv184a10().context("built-in parameters")?,
    };
    let scenario = match &a.scenario {
        Some(p) => Scenario::load(p).with_context(|| format!("scenario {}", p.display()))?,
        None => Scenario::bench_series().context("built-in scenario")?,
    };
    let scenario = with_cycles(scenario, a.cycles)?;
    let accumulator = matches!(a.accumulator, OnOff::On);
    let realtime = a.realtime || a.iface.is_some();
    let start_ns = match a.start {
        // up to 1e10 s (year 2286): the frame times stay far from u64's 1.8e19 ns
        Some(s) if s.is_finite() && (0.0..1e10).contains(&s) => (s * 1e6).round() as u64 * 1_000,
        Some(s) => bail!("--start {s}: expected seconds since the Unix epoch, 0 .. 1e10"),
        None => {
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_millis() as u64);
            now * 1_000_000
        }
    };
    for (flag, v) in [("--noise-mpa", a.noise_mpa), ("--noise-deg", a.noise_deg)] {
        if !(v.is_finite() && v >= 0.0) {
            bail!("{flag} {v}: expected a standard deviation >= 0");
        }
    }
    let mut options = VirtualStandOptions {
        seed: a.seed,
        start_ns,
        realtime,
        iface: a.iface.clone().unwrap_or_else(|| a.iface_name.clone()),
        dbc: files.dbc.clone(),
        stand_toml: files.stand_text.clone(),
        ..VirtualStandOptions::default()
    };
    for r in [Role::PPiston, Role::PRod, Role::PAccumulator, Role::PPump] {
        options.noise.insert(r, a.noise_mpa);
    }
    options.noise.insert(Role::Phi, a.noise_deg.to_radians());
    options.faults = a
        .faults
        .iter()
        .map(|f| parse_fault(f))
        .collect::<Result<_>>()?;
    // Open the interface before simulating, so that a missing one fails at once.
    let sender = a.iface.as_deref().map(SocketCanSender::open).transpose()?;

    let spinner = progress("{spinner} {msg}");
    spinner.set_message(format!(
        "simulating {} ({} cycles, accumulator {})",
        scenario.name,
        scenario.cycles,
        if accumulator { "on" } else { "off" }
    ));
    spinner.enable_steady_tick(Duration::from_millis(100));
    let t0 = Instant::now();
    let run =
        hydrobench_model::scenario::run(&params, &scenario, accumulator, SolverChoice::default())
            .with_context(|| format!("simulating scenario {}", scenario.name))?;
    spinner.finish_and_clear();
    let sim_s = t0.elapsed().as_secs_f64();
    let mut source = VirtualStand::new(&run.trace, &files.decoder, &options)
        .context("setting up the virtual stand")?;
    let total = source.total_frames();
    let stop = stop_flag()?;
    let bar = progress("{bar:30} {pos}/{len} frames {msg}");
    bar.set_length(total);
    let t1 = Instant::now();
    let frames;
    if let Some(out) = &a.out {
        let mut meta = run_meta(&files.stand, "virtual-stand", &a.operator, &a.notes);
        meta.extend(virtual_stand::run_metadata(
            &scenario,
            accumulator,
            &options,
        ));
        if let Some(p) = &a.params {
            meta.insert("params".into(), p.display().to_string());
        }
        apply_meta_pairs(&mut meta, &a.meta)?;
        let mut sink = FileSink::create(
            out,
            files.decoder.clone(),
            &files.dbc,
            &files.stand_text,
            &meta,
            // live (real time) runs sync every flush, as `record` does
            SinkOptions {
                fsync: realtime,
                ..SinkOptions::default()
            },
            Rotation::default(),
        )
        .context("starting the recording")?;
        let result = drive(&mut source, &mut sink, &stop, &bar, realtime);
        bar.finish_and_clear();
        let (files_written, counters) = sink
            .finish()
            .with_context(|| format!("finishing {}", out.display()))?;
        let outcome = result.with_context(|| format!("recording into {}", out.display()))?;
        if outcome.stopped {
            eprintln!("interrupted: the file holds what was sent so far");
        }
        report(&files_written, &counters);
        frames = outcome.frames;
    } else if let Some(path) = &a.candump {
        let file =
            std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
        let mut w = BufWriter::new(file);
        let mut buf = Vec::with_capacity(1 << 16);
        let mut name = String::new();
        let mut n = 0u64;
        while !stop.load(Ordering::Relaxed) {
            match source.next_event()? {
                None => break,
                Some(SourceEvent::Interface { name: nm, .. }) => name = nm,
                Some(SourceEvent::Frame(f)) => {
                    write_frame(&mut buf, &name, &f, export_format(f.t_ns, &name, 0));
                    n += 1;
                    if buf.len() > 1 << 15 {
                        w.write_all(&buf)
                            .with_context(|| format!("writing {}", path.display()))?;
                        buf.clear();
                        bar.set_position(n);
                    }
                }
                Some(_) => {}
            }
        }
        w.write_all(&buf)
            .and_then(|()| w.flush())
            .with_context(|| format!("writing {}", path.display()))?;
        bar.finish_and_clear();
        eprintln!("wrote {n} frames to {}", path.display());
        frames = n;
    } else if let (Some(iface), Some(sender)) = (&a.iface, &sender) {
        eprintln!("sending onto {iface} in real time (Ctrl-C to stop)");
        let mut n = 0u64;
        while !stop.load(Ordering::Relaxed) {
            match source.next_event()? {
                None => break,
                Some(SourceEvent::Frame(f)) => {
                    sender.send(&f)?;
                    n += 1;
                    if n.is_multiple_of(256) {
                        bar.set_position(n);
                    }
                }
                Some(_) => {}
            }
        }
        bar.finish_and_clear();
        eprintln!("sent {n} frames onto {iface}");
        frames = n;
    } else {
        bail!("one of --out, --candump, --iface is required");
    }
    let dt = t1.elapsed().as_secs_f64();
    eprintln!(
        "virtual stand: model {sim_s:.2} s, {frames} frames in {dt:.2} s ({:.0} frames/s)",
        frames as f64 / dt.max(1e-9)
    );
    Ok(ExitCode::SUCCESS)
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
            "damage": rec.damage.as_ref().map(ToString::to_string),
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
        "recovered {} messages, {} attachments, {} metadata records of {} into {}; damage: {}",
        report.messages,
        report.attachments,
        report.metadata,
        a.input.display(),
        a.out.display(),
        report
            .damage
            .as_ref()
            .map_or_else(|| "none".to_owned(), ToString::to_string)
    );
    Ok(ExitCode::SUCCESS)
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

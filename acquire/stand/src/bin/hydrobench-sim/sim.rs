//! `hydrobench-sim` (and `hydrobench-acquire sim`): the virtual stand. The stand twin (or, with `--plant model`, the
//! paper's model) simulates the bench series, the stand sends the frames a real stand would
//! send into an MCAP file, a candump log, or onto a SocketCAN interface in real time.
//!
//! With `--protocol canopen` the stand is a CANopen bus (`virtual_stand::CanopenStand`):
//! its pressures come from emulated CiA 404 transmitters that wait for a master. `--iface`
//! puts them on a real bus (the recorder, or any master, starts them there); `--out`
//! records them in-process with the recorder's own master-lite; `--candump` is refused (a
//! log of transmitters nobody starts holds only boot-ups and heartbeats).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::ArgGroup;
use hydrobench_acquire::sink::{CandumpSink, FileSink, Rotation, SinkOptions};
use hydrobench_acquire::source::socketcan::SocketCanSender;
use hydrobench_acquire::source::{Bus, Source, SourceEvent};
use hydrobench_acquire::stand::{Role, StandConfig};
use hydrobench_acquire::tare::Meter;
use hydrobench_model::bench::Accumulator;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{Kind, Scenario};
use hydrobench_stand::twin::TwinArgs;
use hydrobench_stand::virtual_stand::{
    self, CanopenOptions, CanopenStand, InjectedFault, NodeOutage, dbc_roles,
};
use hydrobench_stand::virtual_stand::{VirtualStand, VirtualStandOptions};
use indicatif::ProgressBar;

use hydrobench_acquire::command::on_stop::ReportArgs;
use hydrobench_acquire::command::progress;
use hydrobench_acquire::command::setup::{
    ForceArgs, LiveArgs, NoteArgs, StandArgs, StandFiles, TareArgs, TriggerArgs, accumulator_arg,
    apply_meta_pairs, is_tare_refusal, run_meta, start_canopen,
};
use hydrobench_acquire::cycles_live::LiveCycles;

/// Arguments.
#[derive(clap::Args)]
#[command(group(ArgGroup::new("target").required(true).args(["out", "candump", "iface"])))]
pub struct Args {
    /// Run the stand with or without the energy-recovering accumulator.
    #[arg(long, value_parser = accumulator_arg(), default_value = "on")]
    accumulator: Accumulator,
    /// Number of bench cycles (default: the scenario's; loads repeat when more).
    #[arg(long)]
    cycles: Option<usize>,
    /// Seed of the sensor noise and of the twin's operator.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    plant: TwinArgs,
    /// Model parameter file (default: data/params/lv184a10.toml, built in).
    #[arg(long)]
    params: Option<PathBuf>,
    /// Scenario file (default: data/scenarios/bench-series.toml, built in).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Write an MCAP recording (decoded in-process, as record/import do). An existing file
    /// is refused (see --force); {date}, {time} and {n} in the name make a new name per
    /// run, e.g. --out 'sim-{date}-{n}.mcap'.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write a candump -l log (replayable with canplayer; an existing file is refused
    /// unless --force).
    #[arg(long)]
    candump: Option<PathBuf>,
    #[command(flatten)]
    force: ForceArgs,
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
    /// The stand's bus: dbc (every role in a DBC message) or canopen (the roles stand.toml
    /// maps to [canopen] nodes come from emulated CiA 404 transmitters, which boot
    /// pre-operational and send TPDOs at 1 kHz once a master sends NMT Start; a --fault on
    /// such a role is an EMCY; needs --out or --iface and a stand file with a [canopen]
    /// section, e.g. --stand data/stand-canopen.toml).
    #[arg(long, value_enum, default_value = "dbc")]
    protocol: Protocol,
    /// With --protocol canopen: cut a transmitter's power, repeatable: NODE:FROM..TO
    /// (seconds of run time; silent meanwhile, then boot-up, pre-operational again).
    #[arg(long = "node-outage", value_name = "NODE:FROM..TO")]
    node_outages: Vec<String>,
    /// Add a transducer zero error, repeatable: ROLE=VALUE in the role's column unit
    /// (MPa for pressures; e.g. p_piston=0.15): its transmitter sends the true value plus
    /// this, before the noise.
    #[arg(long = "sensor-offset", value_name = "ROLE=VALUE")]
    sensor_offsets: Vec<String>,
    /// Start with a depressurised window of this length [ms] before the bench run (pump
    /// off, valve closed, pressures at 0 gauge plus their offsets and noise): what a tare
    /// (--tare) measures.
    #[arg(long, default_value_t = 0)]
    pre_run_ms: u64,
    #[command(flatten)]
    tare: TareArgs,
    #[command(flatten)]
    stand: StandArgs,
    #[command(flatten)]
    notes: NoteArgs,
    #[command(flatten)]
    live: LiveArgs,
    #[command(flatten)]
    trigger: TriggerArgs,
    #[command(flatten)]
    report: ReportArgs,
}

/// The bus the virtual stand sends on.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Protocol {
    /// Every role in a DBC message.
    Dbc,
    /// Pressures from CiA 404 transmitters (CANopen), the rest from the DBC.
    Canopen,
}

/// Where the frames go.
enum Target {
    Recording(PathBuf),
    Candump(PathBuf),
    Bus(SocketCanSender),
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

/// The run metadata of a simulated recording, before `--meta`: who and what ran
/// (`run_meta`), the virtual stand's options, the twin's run, and the parameter file.
fn sim_meta(
    a: &Args,
    stand: &StandConfig,
    scenario: &Scenario,
    accumulator: bool,
    options: &VirtualStandOptions,
    twin_run: &BTreeMap<String, String>,
) -> BTreeMap<String, String> {
    let mut meta = run_meta(stand, "virtual-stand", &a.notes);
    meta.extend(virtual_stand::run_metadata(scenario, accumulator, options));
    meta.extend(twin_run.iter().map(|(k, v)| (k.clone(), v.clone())));
    if let Some(p) = &a.params {
        meta.insert("params".into(), p.display().to_string());
    }
    meta
}

/// `--start` in ns since the Unix epoch (default: now, to the ms).
fn start_ns(start: Option<f64>) -> Result<u64> {
    Ok(match start {
        // up to 1e10 s (year 2286): the frame times stay far from u64's 1.8e19 ns
        Some(s) if s.is_finite() && (0.0..1e10).contains(&s) => (s * 1e6).round() as u64 * 1_000,
        Some(s) => bail!("--start {s}: expected seconds since the Unix epoch, 0 .. 1e10"),
        None => {
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_millis() as u64);
            now * 1_000_000
        }
    })
}

/// Simulates, then sends the run's frames to the target.
pub fn run(a: Args) -> Result<()> {
    // A CANopen stand's transmitters are emulated here: the DBC decodes its DBC roles, the
    // recorder's master reads the TPDOs from the nodes (`record_canopen`).
    let (files, full_stand) = match a.protocol {
        Protocol::Dbc => (a.stand.load()?, None),
        Protocol::Canopen => {
            let (dbc, stand_text, stand) = a.stand.load_text()?;
            let files = a.stand.build(dbc, stand_text, dbc_roles(&stand))?;
            (files, Some(stand))
        }
    };
    let params = match &a.params {
        Some(p) => Params::load(p).with_context(|| format!("parameters {}", p.display()))?,
        None => Params::lv184a10().context("built-in parameters")?,
    };
    let scenario = match &a.scenario {
        Some(p) => Scenario::load(p).with_context(|| format!("scenario {}", p.display()))?,
        None => Scenario::bench_series().context("built-in scenario")?,
    };
    let scenario = with_cycles(scenario, a.cycles)?;
    a.trigger.check(&files.stand, a.tare.tare.is_some())?;
    if a.trigger.trigger.is_some() && (a.out.is_none() || a.protocol == Protocol::Canopen) {
        bail!(
            "--trigger needs --out with --protocol dbc: it decides which spans go into the recording"
        );
    }
    let accumulator = a.accumulator == Accumulator::On;
    let realtime = a.realtime || a.iface.is_some();
    // Refuse an existing output before the simulation, not after it.
    if let Some(out) = a.out.as_ref().or(a.candump.as_ref()) {
        a.force.refuse_existing(out)?;
    }
    if a.report.report_on_stop.is_some() && a.out.is_none() {
        bail!("--report-on-stop needs --out: the report is of the MCAP recording");
    }
    let report = a.report.prepare(a.force.force)?;
    if a.live.live.is_some() && !(realtime && a.out.is_some()) {
        bail!(
            "--live needs --out and --realtime: it shows a recording while it is written, in real time"
        );
    }
    let live = a.live.open()?;
    for (flag, v) in [("--noise-mpa", a.noise_mpa), ("--noise-deg", a.noise_deg)] {
        if !(v.is_finite() && v >= 0.0) {
            bail!("{flag} {v}: expected a standard deviation >= 0");
        }
    }
    let mut options = VirtualStandOptions {
        seed: a.seed,
        start_ns: start_ns(a.start)?,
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
        .map(|f| {
            f.parse::<InjectedFault>()
                .with_context(|| format!("--fault {f:?}"))
        })
        .collect::<Result<_>>()?;
    for text in &a.sensor_offsets {
        let bad = || format!("--sensor-offset {text:?}: expected ROLE=VALUE, e.g. p_piston=0.15");
        let (k, v) = text.split_once('=').with_context(bad)?;
        let role = Role::from_key(k.trim()).with_context(bad)?;
        let v: f64 = v
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .with_context(bad)?;
        if options.sensor_offset.insert(role, v).is_some() {
            bail!("--sensor-offset: {} given twice", role.key());
        }
    }
    options.pre_run_ms = a.pre_run_ms;
    // a CANopen stand's tare may name its transmitters' roles: the whole stand
    let tare = a.tare.meter(full_stand.as_ref().unwrap_or(&files.stand))?;
    if tare.is_some() && a.out.is_none() {
        bail!("--tare needs --out: the recorder measures the tare while it writes the MCAP file");
    }
    let canopen = match a.protocol {
        Protocol::Dbc => {
            if !a.node_outages.is_empty() {
                bail!("--node-outage needs --protocol canopen (a DBC stand has no nodes)");
            }
            None
        }
        Protocol::Canopen => {
            if a.out.is_none() && a.iface.is_none() {
                bail!(
                    "--protocol canopen --candump: a CANopen stand needs a master (its transmitters send nothing but boot-up and heartbeats until one starts them): use --out (recorded in-process with the recorder's master) or --iface (a master on that bus starts them)"
                );
            }
            if a.live.live.is_some() || (a.realtime && a.out.is_some()) {
                bail!(
                    "--live/--realtime with --protocol canopen --out: the in-process bus runs on simulated time; to watch a CANopen run in real time, put it on a bus (--iface vcan0) and record that with `record --live`"
                );
            }
            let stand = full_stand.as_ref().context("the stand file")?;
            if stand.canopen.is_none() {
                bail!(
                    "--protocol canopen: stand file {} has no [canopen] section (e.g. --stand data/stand-canopen.toml)",
                    a.stand
                        .stand
                        .as_ref()
                        .map_or("(built in)".into(), |p| p.display().to_string())
                );
            }
            let mut c = CanopenOptions::from_stand(stand)?;
            c.outages = a
                .node_outages
                .iter()
                .map(|o| {
                    o.parse::<NodeOutage>()
                        .map_err(|e| anyhow::anyhow!("--node-outage {o:?}: {e}"))
                })
                .collect::<Result<_>>()?;
            // on a real bus the interface loops the master's frames back itself
            c.echo = a.iface.is_none() || a.out.is_some();
            Some(c)
        }
    };
    // Open the interface before simulating, so that a missing one fails at once.
    let target = match (&a.out, &a.candump, &a.iface) {
        (Some(out), _, _) => Target::Recording(out.clone()),
        (None, Some(path), _) => Target::Candump(path.clone()),
        (None, None, Some(iface)) => Target::Bus(SocketCanSender::open(iface)?),
        (None, None, None) => bail!("one of --out, --candump, --iface is required"),
    };

    let spinner = progress::bar("{spinner} {msg}");
    spinner.set_message(format!(
        "simulating {} on the {} ({} cycles, accumulator {}, {})",
        scenario.name,
        a.plant.plant.as_str(),
        scenario.cycles,
        a.accumulator.as_str(),
        a.plant.condition
    ));
    spinner.enable_steady_tick(Duration::from_millis(100));
    let t0 = Instant::now();
    let run = a
        .plant
        .simulate(&params, &scenario, accumulator, a.seed)
        .with_context(|| format!("simulating scenario {}", scenario.name))?;
    spinner.finish_and_clear();
    let sim_s = t0.elapsed().as_secs_f64();
    if let Some(canopen) = canopen {
        let mut bus = CanopenStand::new(&run.trace, &files.decoder, &options, &canopen)
            .context("setting up the virtual CANopen stand")?;
        let stop = progress::stop_flag()?;
        let bar = progress::bar("{bar:30} {pos}/{len} frames {msg}");
        bar.set_length(bus.expected_frames());
        let t1 = Instant::now();
        // the recording's files, for --report-on-stop
        let mut written = Vec::new();
        let frames = match target {
            Target::Recording(out) => {
                let mut meta = sim_meta(
                    &a,
                    &files.stand,
                    &scenario,
                    accumulator,
                    &options,
                    &run.metadata,
                );
                if !canopen.outages.is_empty() {
                    let list: Vec<String> =
                        canopen.outages.iter().map(ToString::to_string).collect();
                    meta.insert("node_outages".into(), list.join(","));
                }
                apply_meta_pairs(&mut meta, &a.notes.meta)?;
                let stand = full_stand.clone().context("the stand file")?;
                let opts = SinkOptions {
                    overwrite: a.force.force,
                    ..SinkOptions::default()
                };
                let sink = (meta, tare, opts);
                let tare = a.tare.meter(&stand)?;
                let (frames, files) =
                    record_canopen(bus, &a.stand, &files, stand, sink, tare, &out, &stop, &bar)?;
                written = files;
                frames
            }
            Target::Bus(sender) => {
                let iface = &options.iface;
                status!(
                    "CANopen transmitters on {iface} in real time, waiting for a master's NMT Start (Ctrl-C to stop)"
                );
                let n = canopen_on_bus(&mut bus, &sender, &stop, &bar)?;
                bar.finish_and_clear();
                status!("sent {n} frames onto {iface}");
                n
            }
            Target::Candump(_) => unreachable!("refused above"),
        };
        let dt = t1.elapsed().as_secs_f64();
        status!(
            "virtual CANopen stand: model {sim_s:.2} s, {frames} frames in {dt:.2} s ({:.0} frames/s)",
            frames as f64 / dt.max(1e-9)
        );
        return report.as_ref().map_or(Ok(()), |r| r.run(&written));
    }
    let mut source = VirtualStand::new(&run.trace, &files.decoder, &options)
        .context("setting up the virtual stand")?;
    let stop = progress::stop_flag()?;
    let bar = progress::bar("{bar:30} {pos}/{len} frames {msg}");
    bar.set_length(source.total_frames());
    let t1 = Instant::now();
    let mut written = Vec::new();
    let frames = match target {
        Target::Recording(out) => {
            let mut meta = sim_meta(
                &a,
                &files.stand,
                &scenario,
                accumulator,
                &options,
                &run.metadata,
            );
            apply_meta_pairs(&mut meta, &a.notes.meta)?;
            // live (real time) runs sync every flush, as `record` does
            let opts = SinkOptions {
                fsync: realtime,
                overwrite: a.force.force,
                ..SinkOptions::default()
            };
            let mut sink = a
                .trigger
                .recorder(&out, &files, &meta, opts, Rotation::default())?;
            let out = sink.out().to_owned();
            if let Some(t) = tare {
                sink.set_tare(t)?;
            }
            let hub = live
                .map(|l| l.start(&mut sink, &meta, &files.decoder))
                .transpose()?;
            let tare = a.tare.meter(&files.stand)?;
            let mut cycles =
                LiveCycles::attach(&mut sink, &files.decoder, &meta, tare, hub.clone())?;
            let result = progress::into_recording(
                &mut source,
                &mut sink,
                &stop,
                &bar,
                realtime,
                hub.as_deref(),
                cycles.as_mut(),
            );
            bar.finish_and_clear();
            let finished = sink.finish();
            let outcome = match result {
                Err(e) if is_tare_refusal(&e) => return Err(e),
                r => r.with_context(|| format!("recording into {}", out.display()))?,
            };
            let (files_written, counters) =
                finished.with_context(|| format!("finishing {}", out.display()))?;
            if outcome.stopped {
                status!("interrupted: the file holds what was sent so far");
            }
            progress::report_written(&files_written, &counters);
            written = files_written;
            outcome.frames
        }
        Target::Candump(path) => {
            let writing = || format!("writing {}", path.display());
            let file = a.force.create(&path)?;
            let mut sink = CandumpSink::new(file);
            let result = progress::into_sink(&mut source, &mut sink, &stop, &bar);
            bar.finish_and_clear();
            let finished = sink.finish();
            let outcome = result.with_context(writing)?;
            finished.with_context(writing)?;
            status!("wrote {} frames to {}", outcome.frames, path.display());
            outcome.frames
        }
        Target::Bus(mut sender) => {
            let iface = &options.iface;
            status!("sending onto {iface} in real time (Ctrl-C to stop)");
            let outcome = progress::into_sink(&mut source, &mut sender, &stop, &bar)?;
            bar.finish_and_clear();
            status!("sent {} frames onto {iface}", outcome.frames);
            outcome.frames
        }
    };
    let dt = t1.elapsed().as_secs_f64();
    status!(
        "virtual stand: model {sim_s:.2} s, {frames} frames in {dt:.2} s ({:.0} frames/s)",
        frames as f64 / dt.max(1e-9)
    );
    report.as_ref().map_or(Ok(()), |r| r.run(&written))
}

/// Records the virtual CANopen bus into `out` with the recorder's master-lite, as `record`
/// does on a real bus ([`start_canopen`]): the survey reads every node (identity, mapping,
/// units into the run metadata), then the nodes are started and watched while the frames
/// go into the file (with `tare`, its zeros measured first); the nodes' counters go into
/// the `acquisition` record; the live cycle watch (`watch_tare`: a meter of the tare's spec
/// for it) writes `/cycles`. Returns the frames recorded and the files written.
#[allow(clippy::too_many_arguments)]
fn record_canopen(
    bus: CanopenStand,
    args: &StandArgs,
    files: &StandFiles,
    stand: StandConfig,
    (mut meta, tare, opts): (BTreeMap<String, String>, Option<Meter>, SinkOptions),
    watch_tare: Option<Meter>,
    out: &Path,
    stop: &AtomicBool,
    bar: &ProgressBar,
) -> Result<(u64, Vec<PathBuf>)> {
    let config = stand
        .canopen
        .clone()
        .context("the stand has no [canopen] section")?;
    let texts = (files.dbc.clone(), files.stand_text.clone(), stand);
    let (mut source, files, extra) =
        start_canopen(bus, args, &config, texts, "on the virtual bus", false, stop)?;
    meta.extend(extra);
    let mut sink = FileSink::create(
        out,
        files.decoder.clone(),
        &files.dbc,
        &files.stand_text,
        &meta,
        opts,
        Rotation::default(),
    )
    .context("starting the recording")?;
    let out = sink.out().to_owned();
    if let Some(t) = tare {
        sink.set_tare(t);
    }
    let mut cycles = LiveCycles::attach(&mut sink, &files.decoder, &meta, watch_tare, None)?;
    let result = progress::into_recording(
        &mut source,
        &mut sink,
        stop,
        bar,
        false,
        None,
        cycles.as_mut(),
    );
    bar.finish_and_clear();
    if let Some(counters) = source.acquisition() {
        // a sink an error already closed has no file to add them to: the error says so
        let _ = sink.add_acquisition(counters);
    }
    let finished = sink.finish();
    let outcome = match result {
        Err(e) if is_tare_refusal(&e) => return Err(e),
        r => r.with_context(|| format!("recording into {}", out.display()))?,
    };
    let (files_written, counters) =
        finished.with_context(|| format!("finishing {}", out.display()))?;
    if outcome.stopped {
        status!("interrupted: the file holds what was sent so far");
    }
    for (id, c) in source.watch().counters() {
        status!(
            "CANopen node {id}: lost {}, restarted {}, emergencies {}",
            c.lost,
            c.restarts,
            c.emergencies
        );
    }
    progress::report_written(&files_written, &counters);
    Ok((outcome.frames, files_written))
}

/// The ids the transmitters answer: NMT (0x000) and SDO requests (0x600..=0x67F).
const MASTER_FILTERS: [(u32, u32); 2] = [(0x000, 0x7FF), (0x600, 0x780)];

/// Frames due this soon are sent at once, with the ones before them: one wake-up per
/// burst instead of one per frame (the emulated CPU of tests/vcan keeps up with the
/// stand's 2,200 frames/s only so).
const SLACK: Duration = Duration::from_micros(500);

/// While sending frames that are due, the requests from the bus are looked at this often.
const LOOK: Duration = Duration::from_millis(1);

/// Runs `bus` in real time on a SocketCAN interface: its frames are sent when the wall
/// clock reaches their time (up to [`SLACK`] early; the bus's first time is now), and the
/// NMT and SDO requests another node sends are handed to the transmitters as they arrive
/// (their answers follow 0.2 ms later). Returns the frames sent.
fn canopen_on_bus(
    bus: &mut CanopenStand,
    sender: &SocketCanSender,
    stop: &AtomicBool,
    bar: &ProgressBar,
) -> Result<u64> {
    sender.listen(&MASTER_FILTERS)?;
    let t_first = bus.now_ns();
    let origin = Instant::now();
    let bus_now = || t_first + origin.elapsed().as_nanos() as u64;
    let (slack, look) = (SLACK.as_nanos() as u64, LOOK.as_nanos() as u64);
    let mut looked = 0u64;
    let mut sent = 0u64;
    // one clock read per frame: the emulated CPU of tests/vcan reads the clock slowly
    let mut now = bus_now();
    while !stop.load(Ordering::Relaxed) {
        let Some(due) = bus.next_due_ns() else {
            break;
        };
        if due > now + slack {
            // ahead: wait for a request until the frame is due
            let wait = Duration::from_nanos(due - now - slack).min(Duration::from_millis(100));
            let request = sender.receive(wait)?;
            now = bus_now();
            looked = now;
            if let Some(request) = request {
                bus.advance_to(now);
                bus.transmit(&request)?;
            }
            continue;
        }
        if now >= looked + look {
            // behind or on time: the requests are looked at every millisecond
            looked = now;
            if let Some(request) = sender.receive(Duration::ZERO)? {
                bus.advance_to(now);
                bus.transmit(&request)?;
                continue;
            }
        }
        match bus.next_event()? {
            Some(SourceEvent::Frame(f)) => {
                sender.send(&f)?;
                sent += 1;
                if sent.is_multiple_of(1024) {
                    bar.set_position(bus.position());
                }
            }
            Some(_) => {}
            None => break,
        }
        now = bus_now();
    }
    Ok(sent)
}

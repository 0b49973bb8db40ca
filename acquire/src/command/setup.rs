//! What the commands that write recordings share: the stand files, the run metadata, and
//! the flags of `record` and `import` turned into a [`FileSink`].
// The flags' doc comments are clap's help texts, where `[ms]` is a unit, not a link.
#![allow(rustdoc::broken_intra_doc_links)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::canopen::config::Canopen;
use crate::canopen::eds::Eds;
use crate::canopen::pdo::merge_dbc;
use crate::decode::{DbcEncoding, Decoder, dbc_text};
use crate::live::{self, Hub, LiveTap, Server, SignalView};
use crate::sink::output::{self, Pattern};
use crate::sink::{Rotation, SinkOptions};
use crate::source::Bus;
use crate::source::canopen::{self, CanopenSource, configure, read_eds, survey};
use crate::stand::StandConfig;
use crate::tare::{Meter, TareSpec};
use anyhow::{Context, Result, bail};
use hydrobench_model::bench::{Accumulator, key};

pub use super::files::StandFiles;
pub use super::recorder::{Recorder, TriggerArgs};
use std::sync::atomic::AtomicBool;

/// `--accumulator on|off`, parsed into the run vocabulary's [`Accumulator`].
pub fn accumulator_arg() -> impl clap::builder::TypedValueParser<Value = Accumulator> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(["on", "off"]).try_map(|s| s.parse::<Accumulator>())
}

/// The stand description.
#[derive(clap::Args)]
pub struct StandArgs {
    /// DBC file (default: the repository's data/stand.dbc, built in).
    #[arg(long)]
    pub dbc: Option<PathBuf>,
    /// Stand role mapping (default: the repository's data/stand.toml, built in).
    #[arg(long)]
    pub stand: Option<PathBuf>,
    /// Text encoding of the DBC file: auto (UTF-8 if valid, else Windows-1252), utf-8 or
    /// cp1252. The recording keeps the DBC as UTF-8.
    #[arg(long, default_value = "auto")]
    pub dbc_encoding: DbcEncoding,
}

/// Who ran the test, free text and extra keys for the `run` metadata.
#[derive(clap::Args)]
pub struct NoteArgs {
    /// Who ran the test.
    #[arg(long)]
    pub operator: Option<String>,
    /// Free text.
    #[arg(long)]
    pub notes: Option<String>,
    /// Extra run metadata, repeatable.
    #[arg(long = "meta", value_name = "KEY=VALUE")]
    pub meta: Vec<String>,
}

/// Measuring the transducers' zeros at the start (`--tare`).
#[derive(clap::Args)]
pub struct TareArgs {
    /// Tare these pressure transducers (comma-separated roles, e.g. p_piston,p_rod): their
    /// zero is measured during the first --tare-ms of the recording, which must be taken
    /// with the pump off and the system depressurised; it goes into the `tare` metadata
    /// record and the analysis subtracts it. A signal that is not still is refused, and
    /// the file is removed (docs/calibration.md).
    #[arg(long, value_name = "ROLES")]
    pub tare: Option<String>,
    /// The tare window from the first frame [ms].
    #[arg(long, requires = "tare", default_value_t = crate::tare::DEFAULT_WINDOW_MS)]
    pub tare_ms: u64,
}

impl TareArgs {
    /// The tare meter for `stand`, when `--tare` is given.
    pub fn meter(&self, stand: &StandConfig) -> Result<Option<Meter>> {
        let Some(roles) = &self.tare else {
            return Ok(None);
        };
        let spec = TareSpec::parse(roles, self.tare_ms)?;
        Ok(Some(Meter::new(spec, stand)?))
    }
}

/// True when `e` is a refused tare (its files were removed: no "kept" context fits).
pub fn is_tare_refusal(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        matches!(
            c.downcast_ref::<crate::Error>(),
            Some(crate::Error::Tare(_))
        )
    })
}

/// Watching the run live (`--live`).
#[derive(clap::Args)]
pub struct LiveArgs {
    /// Serve the run live on this port (PORT alone: 127.0.0.1): the Foxglove WebSocket
    /// protocol (ws://ADDR:PORT, for Foxglove and Lichtblick) and a live page
    /// (http://ADDR:PORT/).
    #[arg(long, value_name = "[ADDR:]PORT")]
    pub live: Option<String>,
    /// The token the live page's "mark" needs (default: a random one, printed at start).
    #[arg(long, requires = "live")]
    pub live_token: Option<String>,
}

/// 16 hex digits from the OS's random source (the time, should it be unreadable).
fn random_token() -> String {
    use std::io::Read;
    let mut b = [0u8; 8];
    let read = std::fs::File::open("/dev/urandom").and_then(|mut f| f.read_exact(&mut b));
    if read.is_err() {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        b = (t ^ u64::from(std::process::id()) << 32).to_le_bytes();
    }
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// A live port bound (`--live`), not yet serving.
pub struct Live {
    server: Server,
    token: String,
}

impl LiveArgs {
    /// Binds the live port when `--live` is given (before anything is simulated or
    /// created, so that a bad address or a port in use fails at once).
    pub fn open(&self) -> Result<Option<Live>> {
        let Some(text) = &self.live else {
            return Ok(None);
        };
        let addr = live::parse_addr(text)?;
        let token = self.live_token.clone().unwrap_or_else(random_token);
        if token.is_empty() || !token.bytes().all(|b| b.is_ascii_alphanumeric()) {
            bail!("--live-token {token:?}: expected letters and digits only");
        }
        Ok(Some(Live {
            server: Server::bind(addr)?,
            token,
        }))
    }
}

impl Live {
    /// Serves the run of `sink` (metadata `run`), after printing where to look; the hub
    /// (for the status figures).
    pub fn start(
        self,
        sink: &mut Recorder,
        run: &BTreeMap<String, String>,
        decoder: &Decoder,
    ) -> Result<Arc<Hub>> {
        let Live { server, token } = self;
        let hub = Hub::new(run.clone(), SignalView::of(decoder), token.clone());
        sink.set_tap(Box::new(LiveTap::new(Arc::clone(&hub))))?;
        let addr = server.addr();
        server.serve(Arc::clone(&hub))?;
        if !addr.ip().is_loopback() {
            status!(
                "warning: --live {addr} accepts connections from other machines: anyone who reaches it sees the run (marks need the token)"
            );
        }
        status!("live: http://{addr}/?token={token} (Foxglove/Lichtblick: ws://{addr})");
        Ok(hub)
    }
}

/// The output file and run metadata of `record` and `import`.
#[derive(clap::Args)]
#[allow(missing_docs)] // the flattened groups document their own flags
pub struct RunArgs {
    /// Output MCAP file. An existing file is refused (see --force); {date}, {time} and {n}
    /// in the name make a new name per run: --out 'run-{date}-{n}.mcap' writes
    /// run-2026-12-23-001.mcap, then -002, ... (UTC; {n} is the lowest free number).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub force: ForceArgs,
    #[command(flatten)]
    pub stand: StandArgs,
    #[command(flatten)]
    pub notes: NoteArgs,
    /// Accumulator configuration of the run.
    #[arg(long, value_parser = accumulator_arg())]
    pub accumulator: Option<Accumulator>,
    /// Load on the boom [kg].
    #[arg(long)]
    pub load_kg: Option<f64>,
    /// Oil temperature at the start [degC].
    #[arg(long)]
    pub t_oil_c: Option<f64>,
    /// Close and flush chunks at least this often [ms] (frame time and wall time).
    #[arg(long, default_value_t = 500)]
    pub flush_ms: u64,
    /// Start a new file after this size (bytes, or with K/M/G suffix).
    #[arg(long)]
    pub rotate_size: Option<String>,
    /// Start a new file after this much time (seconds, or with s/m/h suffix).
    #[arg(long)]
    pub rotate_duration: Option<String>,
    #[command(flatten)]
    pub live: LiveArgs,
    #[command(flatten)]
    pub tare: TareArgs,
    #[command(flatten)]
    pub trigger: TriggerArgs,
}

/// `--force`: overwrite an output that exists.
#[derive(clap::Args, Clone, Copy)]
pub struct ForceArgs {
    /// Overwrite the output file (and with --rotate-* its numbered files) if it exists;
    /// without it an existing file is refused and left as it was.
    #[arg(long)]
    pub force: bool,
}

impl ForceArgs {
    /// Refuses an existing `out` before any work is done (the sink checks again as it
    /// creates the file); a pattern always finds a free name.
    pub fn refuse_existing(self, out: &Path) -> Result<()> {
        if !Pattern::parse(out).is_pattern() {
            output::refuse_existing(out, self.force)?;
        }
        Ok(())
    }

    /// Creates `out` (a candump log): see [`output::create`].
    pub fn create(self, out: &Path) -> Result<std::fs::File> {
        Ok(output::create(out, self.force)?)
    }
}

fn read_text(path: &Option<PathBuf>, default: &str) -> Result<String> {
    match path {
        Some(p) => std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display())),
        None => Ok(default.to_owned()),
    }
}

impl StandArgs {
    fn name(p: &Option<PathBuf>) -> String {
        p.as_ref()
            .map_or("(built in)".into(), |p| p.display().to_string())
    }

    /// Reads the DBC and stand.toml texts and parses stand.toml.
    pub fn load_text(&self) -> Result<(String, String, StandConfig)> {
        let dbc = match &self.dbc {
            Some(p) => {
                let bytes = std::fs::read(p).with_context(|| format!("reading {}", p.display()))?;
                dbc_text(&bytes, self.dbc_encoding)
                    .with_context(|| format!("DBC {}", p.display()))?
            }
            None => crate::STAND_DBC.to_owned(),
        };
        let stand_text = read_text(&self.stand, crate::STAND_TOML)?;
        let stand = StandConfig::from_toml_str(&stand_text)
            .with_context(|| format!("stand file {}", Self::name(&self.stand)))?;
        Ok((dbc, stand_text, stand))
    }

    /// The EDS files of a CANopen stand (relative to stand.toml's folder).
    pub fn eds(&self, stand: &StandConfig) -> Result<BTreeMap<u8, Eds>> {
        let Some(config) = &stand.canopen else {
            return Ok(BTreeMap::new());
        };
        let base = self
            .stand
            .as_ref()
            .and_then(|p| p.parent())
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        Ok(read_eds(config, &base)?)
    }

    /// Reads and parses the stand files. A CANopen stand's TPDOs decode by its EDS files
    /// here (no bus to read them from: `import`, `sim`); `record` reads them from the
    /// nodes instead ([`StandArgs::build`] after the survey).
    pub fn load(&self) -> Result<StandFiles> {
        let (mut dbc, stand_text, stand) = self.load_text()?;
        if stand.canopen.is_some() {
            let network = canopen::offline(&stand, self.eds(&stand)?).with_context(|| {
                format!("CANopen nodes of stand file {}", Self::name(&self.stand))
            })?;
            dbc = merge_dbc(&dbc, &network.dbc);
        }
        self.build(dbc, stand_text, stand)
    }

    /// The stand files with `dbc` (the stand's, or it merged with a CANopen network's).
    pub fn build(&self, dbc: String, stand_text: String, stand: StandConfig) -> Result<StandFiles> {
        let decoder = Decoder::new(&dbc, &stand).with_context(|| {
            if stand.canopen.is_some() {
                format!(
                    "DBC {} with the CANopen nodes' TPDOs",
                    Self::name(&self.dbc)
                )
            } else {
                format!("DBC {}", Self::name(&self.dbc))
            }
        })?;
        for w in decoder.warnings() {
            status!("warning: DBC {}: {w}", Self::name(&self.dbc));
        }
        if !stand.j1939_section {
            // A stand.toml from before the section (its recorder read markers everywhere):
            // say what changed for the roles, once, where the user can fix it.
            let mut plain: Vec<&str> = Vec::new();
            for r in stand.roles.iter().filter(|r| r.canopen.is_none()) {
                let markers = decoder
                    .messages()
                    .iter()
                    .any(|m| m.name == r.message && m.markers);
                if !markers && !plain.contains(&r.message.as_str()) {
                    plain.push(&r.message);
                }
            }
            if !plain.is_empty() {
                status!(
                    "warning: stand file {}: no [j1939] section: J1939 markers (top byte 0xFE = error, 0xFF = not available) are not read on the roles' messages {}, such values count as out of range; list the messages whose senders send markers under [j1939] messages (an empty list: none, without this warning)",
                    Self::name(&self.stand),
                    plain.join(", ")
                );
            }
        }
        Ok(StandFiles {
            dbc,
            stand_text,
            stand,
            decoder,
        })
    }
}

/// A CANopen stand's recording source: reads the nodes of `config` on `bus` (`where_`:
/// "on vcan0" for the messages), says what it found, and returns the source that starts
/// and watches them, the stand files with their TPDOs merged into the DBC, and the
/// nodes' run metadata.
pub fn start_canopen<B: Bus>(
    mut bus: B,
    args: &StandArgs,
    config: &Canopen,
    (dbc, stand_text, stand): (String, String, StandConfig),
    where_: &str,
    configure_nodes: bool,
    stop: &AtomicBool,
) -> Result<(CanopenSource<B>, StandFiles, BTreeMap<String, String>)> {
    let eds = args.eds(&stand)?;
    let ids: Vec<String> = config.nodes.iter().map(|n| n.id.to_string()).collect();
    status!("reading CANopen node {} {where_} (SDO)", ids.join(", "));
    let (mut network, mut seen) = survey(&mut bus, &stand, eds, stop)
        .with_context(|| format!("reading the CANopen nodes {where_}"))?;
    if configure_nodes {
        for f in configure(&mut bus, &mut network, config, stop, &mut seen)? {
            status!("warning: {f}");
        }
        for n in &network.nodes {
            for c in &n.configured {
                status!("node {}: wrote {c}", n.id);
            }
        }
    }
    for w in &network.warnings {
        status!("warning: {w}");
    }
    for n in network.nodes.iter().filter(|n| !n.silent) {
        let meta = n.metadata();
        let get = |k: &str| meta.get(&format!("canopen.node{}.{k}", n.id)).cloned();
        status!(
            "node {} ({}): {}, serial {}, {} TPDO(s), heartbeat {} ms",
            n.id,
            n.name,
            get("device_name").unwrap_or_else(|| "no device name".into()),
            get("serial_number").unwrap_or_else(|| "?".into()),
            n.tpdos.len(),
            get("heartbeat_ms").unwrap_or_else(|| "?".into())
        );
    }
    let merged = merge_dbc(&dbc, &network.dbc);
    let files = args.build(merged, stand_text, stand)?;
    let extra = network.metadata();
    Ok((
        CanopenSource::new(bus, config, &network, seen),
        files,
        extra,
    ))
}

/// The `run` metadata every command writes: stand, source, tool, start, operator, notes,
/// the transducers' calibrations (`calibration.<role>.*`).
pub fn run_meta(stand: &StandConfig, source: &str, notes: &NoteArgs) -> BTreeMap<String, String> {
    let mut meta = crate::calibration::metadata(&stand.calibration);
    meta.insert(key::STAND.to_owned(), stand.name.clone());
    meta.insert(key::SOURCE.to_owned(), source.to_owned());
    meta.insert(
        key::TOOL.to_owned(),
        concat!("hydrobench-acquire ", env!("CARGO_PKG_VERSION")).to_owned(),
    );
    let started = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    meta.insert(
        key::RECORDING_STARTED_UNIX_NS.to_owned(),
        started.to_string(),
    );
    if let Some(v) = &notes.operator {
        meta.insert(key::OPERATOR.to_owned(), v.clone());
    }
    if let Some(v) = &notes.notes {
        meta.insert(key::NOTES.to_owned(), v.clone());
    }
    meta
}

/// Adds the `--meta KEY=VALUE` pairs (they override what is there).
pub fn apply_meta_pairs(meta: &mut BTreeMap<String, String>, pairs: &[String]) -> Result<()> {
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

impl RunArgs {
    /// Starts the recording of `source` (the `source` metadata value); `fsync` syncs every
    /// chunk flush to the disk (live recordings). With `--live`, also the live server.
    pub fn create_sink(&self, source: &str, fsync: bool) -> Result<(Recorder, Option<Arc<Hub>>)> {
        let live = self.live.open()?;
        let files = self.stand.load()?;
        self.create_sink_with(live, &files, &BTreeMap::new(), source, fsync)
    }

    /// [`RunArgs::create_sink`] with stand files already loaded, `extra` added to the run
    /// metadata (before `--meta`), and the live port already bound.
    pub fn create_sink_with(
        &self,
        live: Option<Live>,
        files: &StandFiles,
        extra: &BTreeMap<String, String>,
        source: &str,
        fsync: bool,
    ) -> Result<(Recorder, Option<Arc<Hub>>)> {
        let tare = self.tare.meter(&files.stand)?;
        self.trigger.check(&files.stand, tare.is_some())?;
        let mut meta = run_meta(&files.stand, source, &self.notes);
        meta.extend(extra.iter().map(|(k, v)| (k.clone(), v.clone())));
        if let Some(a) = self.accumulator {
            meta.insert(key::ACCUMULATOR.to_owned(), a.as_str().to_owned());
        }
        if let Some(v) = self.load_kg {
            meta.insert(key::LOAD_KG.to_owned(), v.to_string());
        }
        if let Some(v) = self.t_oil_c {
            meta.insert(key::T_OIL_C.to_owned(), v.to_string());
        }
        apply_meta_pairs(&mut meta, &self.notes.meta)?;
        if self.flush_ms == 0 {
            bail!("--flush-ms must be at least 1");
        }
        let opts = SinkOptions {
            flush_ns: self.flush_ms * 1_000_000,
            fsync,
            overwrite: self.force.force,
            ..SinkOptions::default()
        };
        let rotation = Rotation {
            size_bytes: self.rotate_size.as_deref().map(parse_size).transpose()?,
            duration_ns: self
                .rotate_duration
                .as_deref()
                .map(parse_duration_ns)
                .transpose()?,
        };
        let mut sink = self
            .trigger
            .recorder(&self.out, files, &meta, opts, rotation)?;
        if let Some(t) = tare {
            status!(
                "tare: keep the pump off and the system depressurised for the first {} ms",
                t.window_ms()
            );
            sink.set_tare(t)?;
        }
        let hub = live
            .map(|l| l.start(&mut sink, &meta, &files.decoder))
            .transpose()?;
        Ok((sink, hub))
    }
}

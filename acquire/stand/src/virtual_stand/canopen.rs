//! [`CanopenStand`]: the virtual stand as a CANopen bus. The stand's pressures come from
//! emulated CiA 404 transmitters ([`crate::device`]) that a master must start;
//! the other roles still come from the stand's DBC messages, sent by a [`VirtualStand`].
//!
//! The bus is simulated, in time order, on one clock ([`Bus::now_ns`]: the time of the
//! event handed out last):
//!
//! - every transmitter powers up [`BOOT_LEAD_NS`] (0.5 s) before the trace's t = 0 (before
//!   its pre-run window, [`VirtualStandOptions::pre_run_ms`], when it has one; node
//!   `i` of the list `i * 100 us` later) and sends its boot-up message, then heartbeats
//!   every 0x1017 ms (100 ms) while the trace lasts;
//! - its process values are sampled every millisecond of the trace (t = 0, or the start
//!   of the pre-run window, .. the end; node `i` `i * 100 us` after the tick, in the slots
//!   of the DBC pressure messages it replaces), each what the DBC stand's transducer would
//!   measure (the role's trace column interpolated, 0 gauge in the pre-run window, plus
//!   the role's `sensor_offset` and noise); a sample goes out as TPDO 1 only when the node is operational (on
//!   a real bus nobody sees the samples before NMT Start);
//! - what the master sends ([`Bus::transmit`]) is on the bus at once: it comes out of the
//!   source at that time (a real bus loops it back; `echo: false` leaves it out, for a bus
//!   whose interface sends it already), and the transmitters answer [`RESPONSE_NS`]
//!   (0.2 ms) later;
//! - a node outage ([`NodeOutage`], `sim --node-outage NODE:FROM..TO`): power goes at
//!   FROM, comes back at TO with a boot-up (pre-operational again, its settings gone);
//! - an injected fault ([`InjectedFault`](super::InjectedFault), `sim --fault`) on a role a transmitter
//!   measures is an emergency message at FROM and the error reset at TO (the marker is
//!   the DBC stand's: a transmitter sends EMCY 0x5000 for both); faults on DBC roles go to
//!   the DBC stand as before.
//!
//! The DBC messages sent are those that carry one of the stand's DBC roles (stand.dbc's
//! `BoomAngle`, `ValveCommand`, `ET1_OilCooler` for data/stand-canopen.toml): the
//! pressure modules' messages (and `StandStatus`, whose fault flags are theirs) are what
//! the transmitters replace.

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use hydrobench_model::trace::Trace;

use super::dbc::{PHASE_STEP_NS, VirtualStand, VirtualStandOptions};
use crate::device::{Channel, Identity, Transmitter, TransmitterConfig, process_value_type};
use crate::{Error, Result};
use hydrobench_can::canopen::od::{DataType, PhysicalUnit};
use hydrobench_can::decode::Decoder;
use hydrobench_can::frame::Frame;
use hydrobench_can::source::{Bus, Source, SourceEvent};
use hydrobench_can::stand::{Role, StandConfig};

/// How long before the trace's t = 0 the transmitters power up \[ns\].
pub const BOOT_LEAD_NS: u64 = 500_000_000;
/// How long a transmitter takes to answer a request \[ns\].
pub const RESPONSE_NS: u64 = 200_000;
/// The process values' sampling period \[ns\] (1 kHz, the DBC pressures' rate).
pub const SAMPLE_NS: u64 = 1_000_000;

/// One transmitter of the stand: the device and the role each channel measures.
#[derive(Debug, Clone, PartialEq)]
pub struct CanopenNode {
    /// The emulated device.
    pub device: TransmitterConfig,
    /// The role of channel 1, 2, ... (`None`: the channel sends 0).
    pub roles: Vec<Option<Role>>,
}

/// A transmitter without power from `from_s` to `to_s` (seconds of trace time); its text
/// is `NODE:FROM..TO` (`sim --node-outage 6:1.0..2.0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeOutage {
    /// The node id.
    pub node: u8,
    /// Power goes \[s of trace time\].
    pub from_s: f64,
    /// Power comes back: boot-up \[s of trace time\].
    pub to_s: f64,
}

impl FromStr for NodeOutage {
    type Err = String;

    /// Parses `NODE:FROM..TO`; the error says which part is wrong.
    fn from_str(text: &str) -> std::result::Result<Self, String> {
        let (node, range) = text
            .split_once(':')
            .ok_or("expected NODE:FROM..TO, e.g. 6:1.0..2.0")?;
        let node: u8 = node
            .trim()
            .parse()
            .ok()
            .filter(|n| hydrobench_can::canopen::valid_node(u32::from(*n)))
            .ok_or_else(|| format!("node {node:?}: expected a node id 1..=127"))?;
        let (from, to) = range
            .split_once("..")
            .ok_or("no FROM..TO (seconds of run time)")?;
        let seconds = |x: &str| {
            x.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("{x:?} is not a number of seconds"))
        };
        let (from_s, to_s) = (seconds(from)?, seconds(to)?);
        if from_s >= to_s {
            return Err(format!(
                "{from_s}..{to_s}: the end must come after the start"
            ));
        }
        Ok(NodeOutage { node, from_s, to_s })
    }
}

impl fmt::Display for NodeOutage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}..{}", self.node, self.from_s, self.to_s)
    }
}

/// The CANopen half of the virtual stand.
#[derive(Debug, Clone, PartialEq)]
pub struct CanopenOptions {
    /// The transmitters.
    pub nodes: Vec<CanopenNode>,
    /// Power cuts.
    pub outages: Vec<NodeOutage>,
    /// The master's frames come out of the source too (as a bus loops them back).
    pub echo: bool,
}

impl CanopenOptions {
    /// The transmitters of `stand`'s `[canopen]` nodes and CANopen roles
    /// ([`transmitters_of`]), no outage, echo on.
    pub fn from_stand(stand: &StandConfig) -> Result<CanopenOptions> {
        Ok(CanopenOptions {
            nodes: transmitters_of(stand)?,
            outages: Vec::new(),
            echo: true,
        })
    }
}

/// `stand` without its CANopen roles: what the DBC messages carry (the virtual stand's
/// DBC half, and its decoder).
pub fn dbc_roles(stand: &StandConfig) -> StandConfig {
    let mut s = stand.clone();
    s.roles.retain(|r| r.canopen.is_none());
    s
}

/// The unit and decimal digits a transmitter reports a role in stand.toml's `unit` with:
/// Pa, kPa, MPa (CiA 303-2 pascal, prefix 0, 3, 6); an integer process value gets the
/// digits of 0.1 kPa resolution (Pa: 0, kPa: 1, MPa: 4; INTEGER16, whose range is
/// small: kPa 0, MPa 2).
fn channel_for(unit: &str, pv: DataType) -> Option<Channel> {
    let (code, digits32, digits16) = match unit {
        "Pa" => (0x0022_0000, 0, 0),
        "kPa" => (0x0322_0000, 1, 0),
        "MPa" => (0x0622_0000, 4, 2),
        _ => return None,
    };
    let digits = if pv.is_float() {
        0
    } else if pv == DataType::INTEGER16 {
        digits16
    } else {
        digits32
    };
    Some(Channel {
        unit: PhysicalUnit(code),
        digits,
    })
}

/// One emulated transmitter per node of `stand`'s `[canopen]` section, from its roles
/// (`node`, `object`, `subindex`, `unit`): the object is its process value (one per
/// node), the subindices its channels (a channel no role names sends 0); identity
/// (0x1018) and device name (0x1008) made up per node: vendor 0x00484231 ("HB1"), product
/// 0x0404xxxx (xxxx: the process value's data type), revision 0x00020001, serial 2026000 +
/// node. Errors name the node or role: a node without a role, two objects on one node, an
/// object that is not a CiA 404 process value, a unit other than Pa, kPa, MPa.
pub fn transmitters_of(stand: &StandConfig) -> Result<Vec<CanopenNode>> {
    let bad = |m: String| Error::Stand(format!("virtual CANopen stand: {m}"));
    let Some(canopen) = &stand.canopen else {
        return Err(bad("the stand has no [canopen] section".into()));
    };
    let mut out = Vec::new();
    for node in &canopen.nodes {
        let roles: Vec<(&hydrobench_can::stand::RoleMap, u16, u8)> = stand
            .roles
            .iter()
            .filter_map(|r| match r.canopen {
                Some((n, index, sub)) if n == node.id => Some((r, index, sub)),
                _ => None,
            })
            .collect();
        let Some(&(_, object, _)) = roles.first() else {
            return Err(bad(format!(
                "node {} has no role (node = {} under [roles.*]): nothing to emulate",
                node.id, node.id
            )));
        };
        if let Some((r, other, _)) = roles.iter().find(|(_, o, _)| *o != object) {
            return Err(bad(format!(
                "[roles.{}] node {} object 0x{other:04X}: the node's other roles map 0x{object:04X}; an emulated transmitter has one process-value object",
                r.role.key(),
                node.id
            )));
        }
        let pv = process_value_type(object).ok_or_else(|| {
            bad(format!(
                "[roles.{}] object 0x{object:04X}: not a CiA 404 process value (0x6130 REAL32, 0x7130 INTEGER16, 0x9130 INTEGER32)",
                roles[0].0.role.key()
            ))
        })?;
        let n_channels = roles.iter().map(|(_, _, s)| *s).max().unwrap_or(1).max(1);
        let mut channels = vec![None; usize::from(n_channels)];
        let mut role_of = vec![None; usize::from(n_channels)];
        for (r, _, sub) in &roles {
            if *sub == 0 {
                return Err(bad(format!(
                    "[roles.{}] subindex 0: a process value's channels are subindex 1, 2, ...",
                    r.role.key()
                )));
            }
            let ch = channel_for(&r.unit, pv).ok_or_else(|| {
                bad(format!(
                    "[roles.{}] unit \"{}\": the emulated transmitters report Pa, kPa or MPa",
                    r.role.key(),
                    r.unit
                ))
            })?;
            channels[usize::from(*sub) - 1] = Some(ch);
            role_of[usize::from(*sub) - 1] = Some(r.role);
        }
        let first = channels.iter().flatten().next().copied();
        let channels: Vec<Channel> = channels
            .into_iter()
            .map(|c| {
                c.or(first).unwrap_or(Channel {
                    unit: PhysicalUnit(0x0622_0000),
                    digits: 0,
                })
            })
            .collect();
        let unit = channels[0].unit.text().unwrap_or_default();
        out.push(CanopenNode {
            device: TransmitterConfig {
                node: node.id,
                device_name: format!(
                    "HB-PT404 {}-channel pressure transmitter ({}, {unit})",
                    channels.len(),
                    pv.name()
                ),
                hardware_version: "rev C".into(),
                software_version: "2.1.0".into(),
                identity: Identity {
                    vendor_id: 0x0048_4231,
                    product_code: 0x0404_0000 | u32::from(pv.0),
                    revision: 0x0002_0001,
                    serial: 2_026_000 + u32::from(node.id),
                },
                pv_object: object,
                channels,
                heartbeat_ms: 100,
                event_timer_ms: 1,
            },
            roles: role_of,
        });
    }
    Ok(out)
}

/// The factor from MPa (the pressure roles' column unit) to a channel's unit (a CiA 303-2
/// pascal with a decimal prefix); `None` for another unit.
fn from_mpa(unit: PhysicalUnit) -> Option<f64> {
    let prefix = i32::from((unit.0 >> 24) as u8 as i8);
    let pascal = (unit.0 >> 16) & 0xFF == 0x22 && unit.0 & 0xFFFF == 0;
    pascal.then(|| 10f64.powi(6 - prefix))
}

/// What happens to a node at a time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Change {
    PowerOn,
    PowerOff,
    Fault { channel: usize, on: bool },
}

#[derive(Debug, Clone)]
struct Node {
    device: Transmitter,
    /// Per channel: the role and the factor from its column unit to the channel's unit.
    channels: Vec<Option<(Role, f64)>>,
    phase_ns: u64,
    next_k: u64,
    /// Sample ticks inside the trace.
    samples: u64,
    /// Power and fault changes, (time, change), in time order.
    changes: Vec<(u64, Change)>,
    next_change: usize,
}

/// What the bus does next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Next {
    Pending,
    Change(usize),
    Heartbeat(usize),
    Sample(usize),
    Dbc,
}

/// The virtual stand as a CANopen bus; see the module documentation.
#[derive(Debug, Clone)]
pub struct CanopenStand {
    dbc: VirtualStand,
    nodes: Vec<Node>,
    /// Frames due at a time: the master's echoed, the transmitters' answers; (time,
    /// sequence) orders them.
    pending: BTreeMap<(u64, u64), Frame>,
    seq: u64,
    now_ns: u64,
    /// The first sample tick \[ns\]: the trace's t = 0 less the pre-run window.
    first_ns: u64,
    start_ns: u64,
    end_ns: u64,
    iface: String,
    echo: bool,
    announced: bool,
    ended: bool,
    sent: u64,
}

/// Nanoseconds of trace time from seconds (negative times before the trace's start).
fn at_ns(start_ns: u64, s: f64) -> u64 {
    let ns = (s * 1e9).round();
    if ns < 0.0 {
        start_ns.saturating_sub((-ns) as u64)
    } else {
        start_ns + ns as u64
    }
}

impl CanopenStand {
    /// The bus for `trace`: the DBC messages of `decoder` that carry one of its stand's
    /// roles, and the transmitters of `canopen`. `options` as for [`VirtualStand`] (its
    /// faults on roles a transmitter measures go to the transmitter). Errors: a
    /// transmitter that cannot be emulated, a role on two channels or also in the DBC,
    /// a channel unit that is not a pressure, an outage of an unknown node, or what
    /// [`VirtualStand::new`] refuses.
    pub fn new(
        trace: &Trace,
        decoder: &Decoder,
        options: &VirtualStandOptions,
        canopen: &CanopenOptions,
    ) -> Result<CanopenStand> {
        let bad = |m: String| Error::Recording(format!("virtual CANopen stand: {m}"));
        let mut measured: Vec<Role> = Vec::new();
        let mut nodes = Vec::new();
        for (i, n) in canopen.nodes.iter().enumerate() {
            let device = Transmitter::new(n.device.clone()).map_err(bad)?;
            if nodes
                .iter()
                .any(|m: &Node| m.device.node() == device.node())
            {
                return Err(bad(format!("node {} twice", device.node())));
            }
            let mut channels = Vec::new();
            for (c, ch) in n.device.channels.iter().enumerate() {
                let Some(role) = n.roles.get(c).copied().flatten() else {
                    channels.push(None);
                    continue;
                };
                if measured.contains(&role) {
                    return Err(bad(format!("role {} on two channels", role.key())));
                }
                if decoder.stand().role(role).is_some() {
                    return Err(bad(format!(
                        "role {} comes from node {} and from the DBC",
                        role.key(),
                        device.node()
                    )));
                }
                let factor = match role {
                    Role::PPiston | Role::PRod | Role::PAccumulator | Role::PPump => {
                        from_mpa(ch.unit)
                    }
                    _ => None,
                }
                .ok_or_else(|| {
                    bad(format!(
                        "node {} channel {}: {} in unit 0x{:08X}: only pressures in pascal units are emulated",
                        device.node(),
                        c + 1,
                        role.key(),
                        ch.unit.0
                    ))
                })?;
                measured.push(role);
                channels.push(Some((role, factor)));
            }
            nodes.push(Node {
                device,
                channels,
                phase_ns: i as u64 * PHASE_STEP_NS,
                next_k: 0,
                samples: 0,
                changes: Vec::new(),
                next_change: 0,
            });
        }
        let mut dbc_options = options.clone();
        dbc_options.faults.retain(|f| !measured.contains(&f.role));
        dbc_options.realtime = false;
        dbc_options.omit_messages.extend(
            decoder
                .messages()
                .iter()
                .filter(|m| m.signals.iter().all(|s| s.role.is_none()))
                .map(|m| m.name.clone()),
        );
        let dbc = VirtualStand::new(trace, decoder, &dbc_options)?;
        let start_ns = options.start_ns;
        let end_ns = at_ns(start_ns, dbc.end_s());
        // the first sample: the trace's t = 0, or the start of its pre-run window
        let first_ns = start_ns - options.pre_run_ms * 1_000_000;
        let boot_ns = first_ns
            .checked_sub(BOOT_LEAD_NS)
            .ok_or_else(|| bad("the run starts before 1970 + 0.5 s".into()))?;
        for (i, node) in nodes.iter_mut().enumerate() {
            node.changes
                .push((boot_ns + i as u64 * PHASE_STEP_NS, Change::PowerOn));
        }
        for o in &canopen.outages {
            let node = nodes
                .iter_mut()
                .find(|n| n.device.node() == o.node)
                .ok_or_else(|| {
                    bad(format!(
                        "--node-outage {o}: no node {} on the stand (nodes {})",
                        o.node,
                        canopen
                            .nodes
                            .iter()
                            .map(|n| n.device.node.to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                })?;
            if !(o.from_s.is_finite() && o.to_s.is_finite() && o.from_s < o.to_s) {
                return Err(bad(format!(
                    "--node-outage {o}: the end must come after the start"
                )));
            }
            node.changes
                .push((at_ns(start_ns, o.from_s), Change::PowerOff));
            node.changes
                .push((at_ns(start_ns, o.to_s), Change::PowerOn));
        }
        for f in options.faults.iter().filter(|f| measured.contains(&f.role)) {
            let ordered = f.from_s.is_finite() && f.to_s.is_finite() && f.from_s < f.to_s;
            if !ordered {
                return Err(bad(format!(
                    "--fault {f}: the end must come after the start"
                )));
            }
            for node in &mut nodes {
                if let Some(channel) = node
                    .channels
                    .iter()
                    .position(|c| c.is_some_and(|(r, _)| r == f.role))
                {
                    for (t, on) in [(f.from_s, true), (f.to_s, false)] {
                        node.changes
                            .push((at_ns(start_ns, t), Change::Fault { channel, on }));
                    }
                }
            }
        }
        for node in &mut nodes {
            // stable: a power-on and a fault at one time keep the order written
            node.changes.sort_by_key(|(t, _)| *t);
        }
        // the clock starts when the last node has power, so that a master which sends at
        // once finds every node up
        let now_ns = boot_ns + nodes.len().saturating_sub(1) as u64 * PHASE_STEP_NS;
        for node in &mut nodes {
            let span = end_ns - first_ns;
            node.samples = if node.phase_ns > span {
                0
            } else {
                (span - node.phase_ns) / SAMPLE_NS + 1
            };
        }
        Ok(CanopenStand {
            dbc,
            nodes,
            pending: BTreeMap::new(),
            seq: 0,
            now_ns,
            first_ns,
            start_ns,
            end_ns,
            iface: options.iface.clone(),
            echo: canopen.echo,
            announced: false,
            ended: false,
            sent: 0,
        })
    }

    /// About how many frames a run sends when a master starts the nodes at once: the DBC
    /// messages, the TPDOs and the heartbeats (for progress bars).
    pub fn expected_frames(&self) -> u64 {
        let span_ns = self.end_ns - self.first_ns + BOOT_LEAD_NS;
        let heartbeats: u64 = self
            .nodes
            .iter()
            .map(|n| {
                let ms = u64::from(n.device.config().heartbeat_ms);
                if ms == 0 {
                    0
                } else {
                    span_ns / (ms * 1_000_000) + 1
                }
            })
            .sum();
        let samples: u64 = self.nodes.iter().map(|n| n.samples).sum();
        self.dbc.total_frames() + samples + heartbeats
    }

    /// The transmitters (their state and object dictionaries now).
    pub fn transmitters(&self) -> impl Iterator<Item = &Transmitter> {
        self.nodes.iter().map(|n| &n.device)
    }

    /// When the next event is due \[ns\] (`None`: the run is over): for a real-time
    /// driver, which sends it when the wall clock gets there.
    pub fn next_due_ns(&self) -> Option<u64> {
        self.next().map(|(t, _)| t)
    }

    /// Moves the bus's clock to `t_ns` (never back): a real-time driver does so before
    /// [`Bus::transmit`], so that the answers come [`RESPONSE_NS`] after the request's
    /// time on the wall clock.
    pub fn advance_to(&mut self, t_ns: u64) {
        self.now_ns = self.now_ns.max(t_ns);
    }

    fn next(&self) -> Option<(u64, Next)> {
        let mut best: Option<(u64, Next)> = None;
        let mut offer = |t: u64, n: Next| {
            if best.is_none_or(|b| (t, n) < b) {
                best = Some((t, n));
            }
        };
        if let Some((&(t, _), _)) = self.pending.first_key_value() {
            offer(t, Next::Pending);
        }
        for (i, node) in self.nodes.iter().enumerate() {
            if let Some((t, _)) = node.changes.get(node.next_change) {
                offer(*t, Next::Change(i));
            }
            if let Some(t) = node.device.next_heartbeat_ns()
                && t <= self.end_ns
            {
                offer(t, Next::Heartbeat(i));
            }
            if node.next_k < node.samples {
                offer(
                    self.first_ns + node.phase_ns + node.next_k * SAMPLE_NS,
                    Next::Sample(i),
                );
            }
        }
        if let Some(t) = self.dbc.next_frame_ns() {
            offer(t, Next::Dbc);
        }
        best
    }

    /// Applies the power and fault changes due by `t_ns` (their frames queued at their
    /// own times), so that what is sent at `t_ns` meets the nodes as they are then.
    fn catch_up(&mut self, t_ns: u64) {
        for i in 0..self.nodes.len() {
            while let Some(&(t, _)) = self.nodes[i].changes.get(self.nodes[i].next_change)
                && t <= t_ns
            {
                if let Some(f) = self.apply_change(i) {
                    self.push(t, f);
                }
            }
        }
    }

    /// The next change of node `i`, applied; its frame, if it sends one.
    fn apply_change(&mut self, i: usize) -> Option<Frame> {
        let node = &mut self.nodes[i];
        let (t, change) = node.changes[node.next_change];
        node.next_change += 1;
        match change {
            Change::PowerOn => Some(node.device.power_on(t)),
            Change::PowerOff => {
                node.device.power_off();
                None
            }
            Change::Fault { channel, on } => node.device.set_fault(channel, on, t),
        }
    }

    fn push(&mut self, t_ns: u64, mut frame: Frame) {
        frame.t_ns = t_ns;
        self.seq += 1;
        self.pending.insert((t_ns, self.seq), frame);
    }

    /// Runs the bus to its next frame.
    fn step(&mut self) -> Result<Option<Frame>> {
        loop {
            let Some((t, what)) = self.next() else {
                return Ok(None);
            };
            self.now_ns = self.now_ns.max(t);
            let frame = match what {
                Next::Pending => self.pending.pop_first().map(|(_, f)| f),
                Next::Change(i) => self.apply_change(i),
                Next::Heartbeat(i) => self.nodes[i].device.heartbeat(t),
                Next::Sample(i) => {
                    // negative in the pre-run window
                    let trace_s = (t as i64 - self.start_ns as i64) as f64 / 1e9;
                    let mut values = [0.0f64; 8];
                    let n = self.nodes[i].channels.len().min(8);
                    for (v, c) in values.iter_mut().zip(&self.nodes[i].channels) {
                        if let Some((role, factor)) = *c {
                            *v = self.dbc.measure(role, trace_s).unwrap_or(0.0) * factor;
                        }
                    }
                    let node = &mut self.nodes[i];
                    node.next_k += 1;
                    node.device.sample(t, &values[..n])
                }
                Next::Dbc => match self.dbc.next_event()? {
                    Some(SourceEvent::Frame(f)) => Some(f),
                    _ => None,
                },
            };
            if let Some(mut f) = frame {
                f.iface = 0;
                self.sent += 1;
                return Ok(Some(f));
            }
        }
    }
}

impl Source for CanopenStand {
    fn next_event(&mut self) -> Result<Option<SourceEvent>> {
        if !self.announced {
            self.announced = true;
            // the DBC stand's own announcement is not passed on
            let _ = self.dbc.next_event()?;
            return Ok(Some(SourceEvent::Interface {
                iface: 0,
                name: self.iface.clone(),
            }));
        }
        if self.ended {
            return Ok(None);
        }
        let frame = self.step()?;
        self.ended = frame.is_none();
        Ok(frame.map(SourceEvent::Frame))
    }

    fn position(&self) -> u64 {
        self.sent
    }
}

impl Bus for CanopenStand {
    /// The frame is on the bus now: it comes out of the source now (with `echo`), and the
    /// transmitters' answers [`RESPONSE_NS`] later. Frames sent after the run's end are
    /// dropped.
    fn transmit(&mut self, frame: &Frame) -> Result<()> {
        if self.ended {
            return Ok(());
        }
        let t = self.now_ns;
        self.catch_up(t);
        if self.echo {
            self.push(t, *frame);
        }
        for i in 0..self.nodes.len() {
            if let Some(answer) = self.nodes[i].device.on_frame(frame, t + RESPONSE_NS) {
                self.push(t + RESPONSE_NS, answer);
            }
        }
        Ok(())
    }

    fn now_ns(&self) -> u64 {
        self.now_ns
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outage_text_is_parsed_and_checked() {
        let o: NodeOutage = "6:1.0..2.5".parse().expect("valid");
        assert_eq!((o.node, o.from_s, o.to_s), (6, 1.0, 2.5));
        assert_eq!(o.to_string(), "6:1..2.5");
        let err = |t: &str| t.parse::<NodeOutage>().expect_err(t);
        assert_eq!(err("6"), "expected NODE:FROM..TO, e.g. 6:1.0..2.0");
        assert_eq!(err("0:1..2"), "node \"0\": expected a node id 1..=127");
        assert_eq!(err("6:1-2"), "no FROM..TO (seconds of run time)");
        assert_eq!(err("6:1..x"), "\"x\" is not a number of seconds");
        assert_eq!(err("6:2..1"), "2..1: the end must come after the start");
    }

    #[test]
    fn units_from_mpa() {
        // kPa: 1 MPa = 1000 kPa; MPa: 1; Pa: 1e6; bar is not a CiA 303-2 pascal
        assert_eq!(from_mpa(PhysicalUnit(0x0322_0000)), Some(1000.0));
        assert_eq!(from_mpa(PhysicalUnit(0x0622_0000)), Some(1.0));
        assert_eq!(from_mpa(PhysicalUnit(0x0022_0000)), Some(1e6));
        assert_eq!(from_mpa(PhysicalUnit(0x062D_0000)), None);
    }
}

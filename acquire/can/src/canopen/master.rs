//! The recorder's CANopen master-lite, sans I/O: [`Survey`] reads each configured node's
//! identity, heartbeat time, TPDO mappings and CiA 404 units by SDO before the recording
//! starts; [`Watch`] starts the nodes (NMT Start) and keeps them running: a heartbeat
//! that stays away is a lost node (an event and a counter), a node that boots up again or
//! reports pre-operational is started again, an emergency message becomes an event.
//!
//! Neither writes to a device's object dictionary; the only commands sent are NMT Start
//! and SDO uploads (reads).

use std::collections::{BTreeMap, VecDeque};

use super::config::{Canopen, HEARTBEAT_PERIODS};
use super::eds::Eds;
use super::emcy::Emergency;
use super::nmt::{self, Command, State};
use super::od::{Access, DataType, Entry, ObjectDictionary, PhysicalUnit, Value};
use super::pdo::{self, Mapped, SignalSpec, Tpdo};
use super::sdo::{self, Step, Upload};
use super::{Cob, sdo_request_id};
use crate::frame::Frame;

/// The CiA 404 analogue-input objects whose type the recorder knows without an EDS
/// (CiA 404 V1.2, 7.4: the process value as REAL32, INTEGER16 and INTEGER32, the status).
pub fn cia404_type(index: u16) -> Option<DataType> {
    Some(match index {
        0x6130 => DataType::REAL32,
        0x7130 => DataType::INTEGER16,
        0x9130 => DataType::INTEGER32,
        0x6150 => DataType::UNSIGNED8,
        _ => return None,
    })
}

/// A CiA 404 process-value object, whose unit (0x6131) and, for the integer ones,
/// decimal digits (0x6132) are read with the same subindex.
fn is_process_value(index: u16) -> bool {
    matches!(index, 0x6130 | 0x7130 | 0x9130)
}

/// What the survey learnt about one node.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NodeInfo {
    /// Node id.
    pub id: u8,
    /// stand.toml's name of it.
    pub name: String,
    /// Values read by SDO (and, with an EDS, its entries), by (index, subindex).
    pub od: ObjectDictionary,
    /// Where the TPDO mapping came from: `sdo` or `eds`.
    pub mapping_source: &'static str,
    /// Its TPDOs.
    pub tpdos: Vec<Tpdo>,
    /// Reads that failed: (what, why).
    pub failures: Vec<(String, String)>,
    /// The node answered no SDO at all.
    pub silent: bool,
    /// What `--canopen-configure` wrote (`0x1017 = 100 (was 0)`).
    pub configured: Vec<String>,
    /// The EDS's `Unit` and `Factor` of its entries (see [`Eds::scaling`]).
    pub eds_scaling: BTreeMap<(u16, u8), (String, f64)>,
}

impl NodeInfo {
    fn u32_at(&self, index: u16, sub: u8) -> Option<u32> {
        self.od
            .value(index, sub)
            .and_then(Value::as_u64)
            .map(|v| v as u32)
    }

    fn text_at(&self, index: u16) -> Option<String> {
        match self.od.value(index, 0)? {
            Value::Text(s) => Some(s.clone()),
            other => Some(other.to_string()),
        }
    }

    /// Records that 0x1017 now holds `ms` (written by `--canopen-configure`).
    pub fn set_heartbeat_ms(&mut self, ms: u16) {
        let was = self.heartbeat_ms();
        self.od.insert(
            0x1017,
            0,
            Entry {
                name: "Producer heartbeat time".into(),
                data_type: DataType::UNSIGNED16,
                access: Access::ReadWrite,
                pdo_mappable: false,
                value: Some(Value::UInt(u64::from(ms))),
            },
        );
        let was = was.map_or_else(|| "unread".to_owned(), |v| v.to_string());
        self.configured.push(format!("0x1017 = {ms} (was {was})"));
    }

    /// Producer heartbeat time (0x1017) \[ms\], as read.
    pub fn heartbeat_ms(&self) -> Option<u16> {
        self.u32_at(0x1017, 0).map(|v| v as u16)
    }

    /// The unit of process value (index, sub): 0x6131 as text, if known.
    pub fn unit(&self, sub: u8) -> Option<String> {
        PhysicalUnit(self.u32_at(0x6131, sub)?).text()
    }

    /// The run metadata of this node (`canopen.node5.serial_number`, ...).
    pub fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        let k = |s: &str| format!("canopen.node{}.{s}", self.id);
        m.insert(k("name"), self.name.clone());
        if let Some(v) = self.u32_at(0x1000, 0) {
            m.insert(k("device_type"), format!("0x{v:08X}"));
        }
        for (index, key) in [
            (0x1008, "device_name"),
            (0x1009, "hardware_version"),
            (0x100A, "software_version"),
        ] {
            if let Some(v) = self.text_at(index) {
                m.insert(k(key), v);
            }
        }
        for (sub, key) in [
            (1, "vendor_id"),
            (2, "product_code"),
            (3, "revision_number"),
        ] {
            if let Some(v) = self.u32_at(0x1018, sub) {
                m.insert(k(key), format!("0x{v:08X}"));
            }
        }
        if let Some(v) = self.u32_at(0x1018, 4) {
            m.insert(k("serial_number"), v.to_string());
        }
        if let Some(v) = self.heartbeat_ms() {
            m.insert(k("heartbeat_ms"), v.to_string());
        }
        m.insert(k("mapping"), self.mapping_source.to_owned());
        for p in &self.tpdos {
            let objects: Vec<String> = p
                .objects
                .iter()
                .map(|o| format!("0x{:04X}:{:02X}/{}", o.index, o.sub, o.bits))
                .collect();
            m.insert(
                k(&format!("tpdo{}", p.number)),
                format!("0x{:03X} {}", p.id, objects.join(" ")),
            );
        }
        for p in &self.tpdos {
            for o in p.objects.iter().filter(|o| is_process_value(o.index)) {
                if let Some(code) = self.u32_at(0x6131, o.sub) {
                    let text = PhysicalUnit(code).text().unwrap_or_else(|| "?".into());
                    m.insert(
                        k(&format!("unit.{}", o.sub)),
                        format!("0x{code:08X} {text}"),
                    );
                }
                if let Some(d) = self.u32_at(0x6132, o.sub) {
                    m.insert(k(&format!("decimal_digits.{}", o.sub)), d.to_string());
                }
            }
        }
        if !self.configured.is_empty() {
            m.insert(k("configured"), self.configured.join("; "));
        }
        for (what, why) in &self.failures {
            m.insert(k(&format!("unread.{what}")), why.clone());
        }
        m
    }
}

/// The survey's result: every node, the DBC that decodes their TPDOs, and warnings.
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    /// The nodes, in stand.toml order.
    pub nodes: Vec<NodeInfo>,
    /// DBC text of every TPDO (see [`pdo::dbc_text`]).
    pub dbc: String,
    /// What the user should know (a silent node, an unknown unit, no heartbeat).
    pub warnings: Vec<String>,
}

impl Network {
    /// All nodes' run metadata, plus `canopen.nodes` (`5,6`).
    pub fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        let ids: Vec<String> = self.nodes.iter().map(|n| n.id.to_string()).collect();
        m.insert("canopen.nodes".to_owned(), ids.join(","));
        for n in &self.nodes {
            m.extend(n.metadata());
        }
        m
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Read {
    /// 0x1000: the first read, the node's presence.
    Probe,
    /// Identity, names, heartbeat time: may be missing.
    Optional,
    /// 0x1800 + n sub 1: a TPDO's COB-ID; an abort ends the TPDO scan.
    TpdoCob(u16),
    /// Other TPDO parameters.
    TpdoParam,
    /// 0x1A00 + n sub 0: the number of mapped objects (the entries are read next).
    MapCount(u16),
    /// Not a read: the mapping is complete, queue the units of its process values.
    Units,
    /// 0x6131 / 0x6132.
    Unit,
}

#[derive(Debug)]
struct NodeSurvey {
    info: NodeInfo,
    queue: VecDeque<(u16, u8, Read)>,
    eds: Option<Eds>,
}

/// TPDOs scanned by SDO (the predefined connection set has 4).
const TPDOS_SCANNED: u16 = 4;

/// Reads every configured node by SDO, one transfer at a time.
#[derive(Debug)]
pub struct Survey {
    nodes: Vec<NodeSurvey>,
    at: usize,
    current: Option<(Upload, Read, u64)>,
    timeout_ns: u64,
    iface: u16,
}

impl Survey {
    /// A survey of `config`'s nodes; `eds` holds the EDS read for a node (its mapping and
    /// object types are then taken from it).
    pub fn new(config: &Canopen, mut eds: BTreeMap<u8, Eds>, iface: u16) -> Survey {
        let nodes = config
            .nodes
            .iter()
            .map(|n| {
                let eds = eds.remove(&n.id);
                let mut queue = VecDeque::new();
                queue.push_back((0x1000, 0, Read::Probe));
                for (index, sub) in [
                    (0x1018, 1),
                    (0x1018, 2),
                    (0x1018, 3),
                    (0x1018, 4),
                    (0x1008, 0),
                    (0x1009, 0),
                    (0x100A, 0),
                    (0x1017, 0),
                ] {
                    queue.push_back((index, sub, Read::Optional));
                }
                let mut od = ObjectDictionary::default();
                let mut eds_scaling = BTreeMap::new();
                if let Some(e) = &eds {
                    od = e.od.clone();
                    eds_scaling = e.scaling.clone();
                } else {
                    queue.push_back((0x1800, 1, Read::TpdoCob(0)));
                }
                let mapping_source = if eds.is_some() { "eds" } else { "sdo" };
                let mut s = NodeSurvey {
                    info: NodeInfo {
                        id: n.id,
                        name: n.name.clone(),
                        od,
                        mapping_source,
                        eds_scaling,
                        ..NodeInfo::default()
                    },
                    queue,
                    eds,
                };
                if s.eds.is_some() {
                    s.queue_units();
                }
                s
            })
            .collect();
        Survey {
            nodes,
            at: 0,
            current: None,
            timeout_ns: config.sdo_timeout_ms * 1_000_000,
            iface,
        }
    }

    /// Every read is answered, failed or timed out.
    pub fn done(&self) -> bool {
        self.current.is_none() && self.at >= self.nodes.len()
    }

    /// The next request to send, when none is in flight.
    pub fn poll(&mut self, now_ns: u64) -> Option<Frame> {
        if self.current.is_some() {
            return None;
        }
        while let Some(n) = self.nodes.get_mut(self.at) {
            if let Some((index, sub, read)) = n.queue.pop_front() {
                if read == Read::Units {
                    n.queue_units();
                    continue;
                }
                let (up, req) = Upload::start(index, sub);
                self.current = Some((up, read, now_ns));
                return Some(Frame::data(
                    now_ns,
                    self.iface,
                    sdo_request_id(n.info.id),
                    &req,
                ));
            }
            self.at += 1;
        }
        None
    }

    /// A frame from the bus: the response in flight, if it is one. Returns a frame to
    /// send (the next segment request, or an abort).
    pub fn on_frame(&mut self, frame: &Frame, now_ns: u64) -> Option<Frame> {
        let node = self.nodes.get(self.at)?.info.id;
        if Cob::of(frame.id, frame.extended) != Some(Cob::SdoResponse(node)) {
            return None;
        }
        let (up, read, _) = self.current.as_mut()?;
        let read = *read;
        let step = up.on_response(frame.payload());
        let (index, sub) = up.target();
        match step {
            Step::Send(req) => {
                if let Some(c) = self.current.as_mut() {
                    c.2 = now_ns;
                }
                Some(Frame::data(now_ns, self.iface, sdo_request_id(node), &req))
            }
            Step::Done(data) => {
                self.current = None;
                self.nodes[self.at].answered(index, sub, read, &data);
                None
            }
            Step::Aborted(code) => {
                self.current = None;
                let why = format!("SDO abort 0x{code:08X}: {}", sdo::abort_text(code));
                self.nodes[self.at].failed(index, sub, read, why);
                None
            }
            Step::Failed { reason, abort } => {
                self.current = None;
                self.nodes[self.at].failed(index, sub, read, reason);
                Some(Frame::data(
                    now_ns,
                    self.iface,
                    sdo_request_id(node),
                    &abort,
                ))
            }
        }
    }

    /// Time passed: a request unanswered for the SDO time-out is aborted (0x05040000).
    pub fn on_time(&mut self, now_ns: u64) -> Option<Frame> {
        let (up, read, sent) = self.current.as_ref()?;
        if now_ns.saturating_sub(*sent) < self.timeout_ns {
            return None;
        }
        let (index, sub) = up.target();
        let read = *read;
        let node = self.nodes[self.at].info.id;
        self.current = None;
        let ms = self.timeout_ns / 1_000_000;
        self.nodes[self.at].failed(index, sub, read, format!("no SDO response within {ms} ms"));
        let abort = sdo::abort_frame(index, sub, sdo::abort::TIMEOUT);
        Some(Frame::data(
            now_ns,
            self.iface,
            sdo_request_id(node),
            &abort,
        ))
    }

    /// The network, once [`Survey::done`]: TPDOs and the DBC that decodes them.
    /// `declared_unit(node, index, sub)` is stand.toml's unit of a role's object, used
    /// when the node does not say its unit. An error names the node and what is missing.
    pub fn finish(
        self,
        declared_unit: &dyn Fn(u8, u16, u8) -> Option<String>,
    ) -> Result<Network, String> {
        let mut warnings = Vec::new();
        let mut nodes = Vec::new();
        for mut n in self.nodes {
            let id = n.info.id;
            if n.info.silent {
                warnings.push(format!(
                    "node {id} ({}) answered no SDO request: it is not on the bus, or another node id",
                    n.info.name
                ));
            }
            n.info.tpdos = pdo::tpdos(&n.info.od, id).map_err(|e| format!("node {id}: {e}"))?;
            for p in &n.info.tpdos {
                if p.transmission <= 240 {
                    warnings.push(format!(
                        "node {id} TPDO{} has transmission type {}: it is sent on SYNC only, which this recorder does not produce (0xFE with an event timer sends it by itself)",
                        p.number, p.transmission
                    ));
                }
            }
            match n.info.heartbeat_ms() {
                Some(0) => warnings.push(format!(
                    "node {id}: producer heartbeat time 0x1017 = 0: the node sends no heartbeat, a lost node goes unnoticed"
                )),
                None if !n.info.silent => warnings.push(format!(
                    "node {id}: producer heartbeat time 0x1017 could not be read: its heartbeat is not watched unless stand.toml sets heartbeat_timeout_ms"
                )),
                _ => {}
            }
            nodes.push(n.info);
        }
        let all: Vec<Tpdo> = nodes.iter().flat_map(|n| n.tpdos.clone()).collect();
        let spec = |node: u8, m: &Mapped| -> Result<SignalSpec, String> {
            let info = nodes
                .iter()
                .find(|n| n.id == node)
                .ok_or_else(|| format!("node {node} unknown"))?;
            let entry = info.od.get(m.index, m.sub);
            let data_type = entry
                .map(|e| e.data_type)
                .or_else(|| cia404_type(m.index))
                .ok_or_else(|| {
                    format!(
                        "node {node} maps 0x{:04X}:{:02X} ({} bits), an object whose type is not known without an EDS: add eds = \"...\" to its [[canopen.nodes]]",
                        m.index, m.sub, m.bits
                    )
                })?;
            let (mut unit, mut factor) = info
                .eds_scaling
                .get(&(m.index, m.sub))
                .cloned()
                .unwrap_or_default();
            if factor == 0.0 || !factor.is_finite() {
                factor = 1.0;
            }
            // a CiA 404 process value: its unit 0x6131 and digits 0x6132 rule; then the
            // EDS's Unit, then stand.toml's
            if is_process_value(m.index) {
                factor = 1.0;
                let eds_unit = std::mem::take(&mut unit);
                let declared = declared_unit(node, m.index, m.sub);
                unit = match (info.unit(m.sub), eds_unit, declared) {
                    (Some(u), _, _) => u,
                    (None, e, _) if !e.is_empty() => e,
                    (None, _, Some(d)) => d,
                    (None, _, None) => String::new(),
                };
                if !data_type.is_float()
                    && let Some(d) = info.u32_at(0x6132, m.sub)
                {
                    if d > 9 {
                        return Err(format!(
                            "node {node}: 0x6132:{:02X} (decimal digits) = {d}: expected 0..=9",
                            m.sub
                        ));
                    }
                    factor = 10f64.powi(-(d as i32));
                }
            }
            let name = entry.map_or_else(
                || info.od.objects.get(&m.index).cloned().unwrap_or_default(),
                |e| e.name.clone(),
            );
            Ok(SignalSpec {
                data_type,
                factor,
                unit,
                comment: format!(
                    "node {node} object 0x{:04X}:{:02X} {} {name}",
                    m.index,
                    m.sub,
                    data_type.name()
                ),
            })
        };
        let ids: Vec<u8> = nodes.iter().map(|n| n.id).collect();
        let dbc = pdo::dbc_text(&all, &ids, &spec)?;
        for n in &nodes {
            for p in &n.tpdos {
                for o in p.objects.iter().filter(|o| is_process_value(o.index)) {
                    let eds_unit = n
                        .eds_scaling
                        .get(&(o.index, o.sub))
                        .is_some_and(|(u, _)| !u.is_empty());
                    if n.unit(o.sub).is_none()
                        && !eds_unit
                        && let Some(d) = declared_unit(n.id, o.index, o.sub)
                    {
                        warnings.push(format!(
                            "node {}: the unit of 0x{:04X}:{:02X} (0x6131:{:02X}) is not known; taking stand.toml's \"{d}\"",
                            n.id, o.index, o.sub, o.sub
                        ));
                    }
                }
            }
        }
        Ok(Network {
            nodes,
            dbc,
            warnings,
        })
    }
}

impl NodeSurvey {
    fn store(&mut self, index: u16, sub: u8, data_type: DataType, data: &[u8]) {
        let Some(value) = data_type.decode(data) else {
            self.info.failures.push((
                format!("0x{index:04X}:{sub:02X}"),
                format!("{} bytes for a {}", data.len(), data_type.name()),
            ));
            return;
        };
        let name = self
            .info
            .od
            .get(index, sub)
            .map_or_else(String::new, |e| e.name.clone());
        self.info.od.insert(
            index,
            sub,
            Entry {
                name,
                data_type,
                access: Access::ReadOnly,
                pdo_mappable: false,
                value: Some(value),
            },
        );
    }

    fn answered(&mut self, index: u16, sub: u8, read: Read, data: &[u8]) {
        let t = match (index, sub) {
            (0x1008..=0x100A, 0) => DataType::VISIBLE_STRING,
            (0x1017, 0) => DataType::UNSIGNED16,
            (0x1800..=0x19FF, 2) => DataType::UNSIGNED8,
            (0x1800..=0x19FF, 5) => DataType::UNSIGNED16,
            (0x1A00..=0x1BFF, 0) => DataType::UNSIGNED8,
            (0x6132, _) => DataType::UNSIGNED8,
            _ => DataType::UNSIGNED32,
        };
        self.store(index, sub, t, data);
        match read {
            Read::TpdoCob(n) => {
                self.queue.push_front((0x1A00 + n, 0, Read::MapCount(n)));
                self.queue.push_front((0x1800 + n, 5, Read::TpdoParam));
                self.queue.push_front((0x1800 + n, 2, Read::TpdoParam));
            }
            Read::MapCount(n) => {
                let count = self.info.u32_at(0x1A00 + n, 0).unwrap_or(0).min(64) as u8;
                // the entries, then the next TPDO (or, after the last, the units)
                let next = if n + 1 < TPDOS_SCANNED {
                    (0x1800 + n + 1, 1, Read::TpdoCob(n + 1))
                } else {
                    (0, 0, Read::Units)
                };
                self.queue.push_front(next);
                for k in (1..=count).rev() {
                    self.queue.push_front((0x1A00 + n, k, Read::TpdoParam));
                }
            }
            _ => {}
        }
    }

    fn failed(&mut self, index: u16, sub: u8, read: Read, why: String) {
        match read {
            Read::Probe => {
                // not there: nothing else is asked
                self.info.silent = true;
                self.queue.clear();
            }
            // no such TPDO: the scan ends there, which is no failure
            Read::TpdoCob(_) => {
                self.queue_units();
                return;
            }
            _ => {}
        }
        self.info
            .failures
            .push((format!("0x{index:04X}:{sub:02X}"), why));
    }

    /// After the mapping: each mapped process value's unit and decimal digits.
    fn queue_units(&mut self) {
        let Ok(tpdos) = pdo::tpdos(&self.info.od, self.info.id) else {
            return;
        };
        let mut seen = Vec::new();
        for p in tpdos {
            for o in p.objects.iter().filter(|o| is_process_value(o.index)) {
                if seen.contains(&o.sub) {
                    continue;
                }
                seen.push(o.sub);
                self.queue.push_back((0x6131, o.sub, Read::Unit));
                let float = self
                    .info
                    .od
                    .get(o.index, o.sub)
                    .map(|e| e.data_type)
                    .or_else(|| cia404_type(o.index))
                    .is_some_and(DataType::is_float);
                if !float {
                    self.queue.push_back((0x6132, o.sub, Read::Unit));
                }
            }
        }
    }
}

/// What [`Watch`] wants done.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Action {
    /// Send this frame.
    Send(Frame),
    /// Write this line to `/events`.
    Event(String),
}

#[derive(Debug, Clone)]
struct Watched {
    id: u8,
    timeout_ns: Option<u64>,
    last_seen_ns: u64,
    lost_at_ns: Option<u64>,
    started_ns: Option<u64>,
    stopped_reported: bool,
}

/// Per-node counters of a [`Watch`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct NodeCounters {
    /// Heartbeat time-outs.
    pub lost: u64,
    /// NMT Start sent after the first (boot-up or pre-operational again).
    pub restarts: u64,
    /// Emergency messages.
    pub emergencies: u64,
}

/// Starts the nodes and keeps them running while the recording runs.
#[derive(Debug, Clone)]
pub struct Watch {
    nodes: Vec<Watched>,
    counters: BTreeMap<u8, NodeCounters>,
    iface: u16,
}

impl Watch {
    /// A watch of `network`'s nodes with `config`'s time-outs (default: 3 x the node's
    /// producer heartbeat time; none when it sends no heartbeat).
    pub fn new(config: &Canopen, network: &Network, iface: u16) -> Watch {
        let nodes = config
            .nodes
            .iter()
            .map(|n| {
                let hb = network
                    .nodes
                    .iter()
                    .find(|i| i.id == n.id)
                    .and_then(NodeInfo::heartbeat_ms)
                    .filter(|&ms| ms > 0);
                let timeout_ms = n
                    .heartbeat_timeout_ms
                    .or_else(|| hb.map(|ms| HEARTBEAT_PERIODS * u64::from(ms)));
                Watched {
                    id: n.id,
                    timeout_ns: timeout_ms.map(|ms| ms * 1_000_000),
                    last_seen_ns: 0,
                    lost_at_ns: None,
                    started_ns: None,
                    stopped_reported: false,
                }
            })
            .collect();
        Watch {
            nodes,
            counters: config
                .nodes
                .iter()
                .map(|n| (n.id, NodeCounters::default()))
                .collect(),
            iface,
        }
    }

    /// The heartbeat time-out of `node` \[ms\], if it is watched.
    pub fn timeout_ms(&self, node: u8) -> Option<u64> {
        self.nodes
            .iter()
            .find(|n| n.id == node)?
            .timeout_ns
            .map(|t| t / 1_000_000)
    }

    /// The counters per node.
    pub fn counters(&self) -> &BTreeMap<u8, NodeCounters> {
        &self.counters
    }

    /// NMT Start to every node (the recording begins).
    pub fn start(&mut self, now_ns: u64, out: &mut Vec<Action>) {
        for n in &mut self.nodes {
            n.last_seen_ns = now_ns;
            n.started_ns = Some(now_ns);
            out.push(Action::Send(Command::Start.frame(now_ns, self.iface, n.id)));
        }
        let ids: Vec<String> = self.nodes.iter().map(|n| n.id.to_string()).collect();
        out.push(Action::Event(format!(
            "CANopen: NMT Start sent to node {}",
            ids.join(", ")
        )));
    }

    /// A frame from the bus.
    pub fn on_frame(&mut self, frame: &Frame, now_ns: u64, out: &mut Vec<Action>) {
        match Cob::of(frame.id, frame.extended) {
            Some(Cob::Heartbeat(_)) => {
                let Some((id, state)) = nmt::parse_heartbeat(frame) else {
                    return;
                };
                let iface = self.iface;
                let Some(n) = self.nodes.iter_mut().find(|n| n.id == id) else {
                    return;
                };
                n.last_seen_ns = now_ns;
                if let Some(at) = n.lost_at_ns.take() {
                    out.push(Action::Event(format!(
                        "CANopen node {id} is back ({}) after {:.3} s without heartbeat",
                        state.as_str(),
                        now_ns.saturating_sub(at) as f64 * 1e-9
                    )));
                }
                let restart = match state {
                    State::BootUp => true,
                    // a node that did not take the Start yet gets it again, at most once
                    // per heartbeat time-out
                    State::PreOperational => n.started_ns.is_none_or(|t| {
                        now_ns.saturating_sub(t) >= n.timeout_ns.unwrap_or(1_000_000_000)
                    }),
                    State::Operational => {
                        n.stopped_reported = false;
                        false
                    }
                    State::Stopped => {
                        if !n.stopped_reported {
                            n.stopped_reported = true;
                            out.push(Action::Event(format!(
                                "CANopen node {id} reports stopped (an NMT Stop from elsewhere); it is left stopped"
                            )));
                        }
                        false
                    }
                };
                if restart {
                    n.started_ns = Some(now_ns);
                    out.push(Action::Send(Command::Start.frame(now_ns, iface, id)));
                    out.push(Action::Event(format!(
                        "CANopen node {id} {}: NMT Start sent",
                        if state == State::BootUp {
                            "booted (boot-up message)"
                        } else {
                            "is pre-operational"
                        }
                    )));
                    if let Some(c) = self.counters.get_mut(&id) {
                        c.restarts += 1;
                    }
                }
            }
            Some(Cob::Emcy(id)) if self.nodes.iter().any(|n| n.id == id) => {
                if let Some(e) = Emergency::parse(id, frame.payload()) {
                    out.push(Action::Event(format!("CANopen {}", e.describe())));
                    if let Some(c) = self.counters.get_mut(&id) {
                        c.emergencies += 1;
                    }
                }
            }
            _ => {}
        }
    }

    /// Time passed: heartbeats overdue make their node lost.
    pub fn on_time(&mut self, now_ns: u64, out: &mut Vec<Action>) {
        for n in &mut self.nodes {
            let Some(timeout) = n.timeout_ns else {
                continue;
            };
            if n.lost_at_ns.is_none() && now_ns.saturating_sub(n.last_seen_ns) > timeout {
                n.lost_at_ns = Some(now_ns);
                out.push(Action::Event(format!(
                    "CANopen node {} lost: no heartbeat for {} ms (time-out {} ms)",
                    n.id,
                    now_ns.saturating_sub(n.last_seen_ns) / 1_000_000,
                    timeout / 1_000_000
                )));
                if let Some(c) = self.counters.get_mut(&n.id) {
                    c.lost += 1;
                }
            }
        }
    }

    /// The counters as `acquisition` metadata (`canopen.node5.lost`, ...).
    pub fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        for (id, c) in &self.counters {
            m.insert(format!("canopen.node{id}.lost"), c.lost.to_string());
            m.insert(format!("canopen.node{id}.restarts"), c.restarts.to_string());
            m.insert(
                format!("canopen.node{id}.emergencies"),
                c.emergencies.to_string(),
            );
        }
        m
    }
}

//! A CANopen bus as a source: the master-lite ([`hydrobench_can::canopen::master`]) runs on a
//! [`Bus`] while its frames are recorded. [`survey`] reads the nodes before the
//! recording exists (the frames seen meanwhile are kept and come out first);
//! [`CanopenSource`] then starts the nodes and watches them, turning lost nodes, restarts
//! and emergencies into notices (the recording's `/events`) and sending its NMT frames
//! onto the bus, whose loop-back records them too.

use std::collections::{BTreeMap, VecDeque};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use super::socketcan::{SocketCanSender, SocketCanSource};
use crate::{Error, Result};
use hydrobench_can::canopen::config::Canopen;
use hydrobench_can::canopen::eds::Eds;
use hydrobench_can::canopen::master::{Action, Network, Survey, Watch};
use hydrobench_can::canopen::sdo::{self, Download, Step};
use hydrobench_can::canopen::{Cob, sdo_request_id};
use hydrobench_can::frame::Frame;
use hydrobench_can::source::{Bus, Source, SourceEvent};
use hydrobench_can::stand::StandConfig;

/// Reads the EDS files stand.toml names, relative to `base` (stand.toml's folder).
pub fn read_eds(config: &Canopen, base: &Path) -> Result<BTreeMap<u8, Eds>> {
    let mut out = BTreeMap::new();
    for n in &config.nodes {
        let Some(file) = &n.eds else {
            continue;
        };
        let path = base.join(file);
        let text = std::fs::read(&path).map_err(|e| {
            Error::file(
                format!("reading EDS {} of node {}", path.display(), n.id),
                e,
            )
        })?;
        // EDS files are often Windows-1252; the names are all this crate reads from them
        let text = String::from_utf8(text)
            .unwrap_or_else(|e| e.into_bytes().iter().map(|&b| char::from(b)).collect());
        let eds = Eds::parse(&text, Some(n.id))
            .map_err(|e| Error::Stand(format!("EDS {} of node {}: {e}", path.display(), n.id)))?;
        out.insert(n.id, eds);
    }
    Ok(out)
}

/// stand.toml's unit of the role fed by (node, index, sub).
fn declared_unit(stand: &StandConfig) -> impl Fn(u8, u16, u8) -> Option<String> + '_ {
    |node, index, sub| {
        stand
            .roles
            .iter()
            .find(|r| r.canopen == Some((node, index, sub)))
            .map(|r| r.unit.clone())
    }
}

/// The network from the EDS files alone, without a bus (`import` of a log): every node
/// needs one for its TPDOs to decode.
pub fn offline(stand: &StandConfig, eds: BTreeMap<u8, Eds>) -> Result<Network> {
    let config = stand
        .canopen
        .as_ref()
        .ok_or_else(|| Error::Stand("no [canopen] section".into()))?;
    let survey = Survey::new(config, eds, 0);
    survey.finish(&declared_unit(stand)).map_err(Error::Stand)
}

/// Reads every node of `stand`'s `[canopen]` on `bus` (SDO, one transfer at a time) until
/// done or `stop`; returns the network and the events seen meanwhile.
pub fn survey<B: Bus>(
    bus: &mut B,
    stand: &StandConfig,
    eds: BTreeMap<u8, Eds>,
    stop: &AtomicBool,
) -> Result<(Network, Vec<SourceEvent>)> {
    let config = stand
        .canopen
        .as_ref()
        .ok_or_else(|| Error::Stand("no [canopen] section".into()))?;
    let mut survey = Survey::new(config, eds, 0);
    let mut seen = Vec::new();
    loop {
        if stop.load(Ordering::Relaxed) {
            return Err(Error::SocketCan(
                "stopped while reading the CANopen nodes".into(),
            ));
        }
        if let Some(f) = survey.poll(bus.now_ns()) {
            bus.transmit(&f)?;
        }
        if survey.done() {
            break;
        }
        let Some(event) = bus.next_event()? else {
            return Err(Error::SocketCan(
                "the bus ended while the CANopen nodes were being read".into(),
            ));
        };
        if let SourceEvent::Frame(f) = &event
            && let Some(reply) = survey.on_frame(f, bus.now_ns())
        {
            bus.transmit(&reply)?;
        }
        seen.push(event);
        if let Some(abort) = survey.on_time(bus.now_ns()) {
            bus.transmit(&abort)?;
        }
    }
    let network = survey.finish(&declared_unit(stand)).map_err(Error::Stand)?;
    Ok((network, seen))
}

/// `record --canopen-configure`: writes each answering node's producer heartbeat time
/// (0x1017, an expedited SDO download) when it differs from stand.toml's `heartbeat_ms`,
/// so that the watch can notice a lost node. Returns what could not be written. This is
/// the only write to a device's object dictionary, and only when the user asks.
pub fn configure<B: Bus>(
    bus: &mut B,
    network: &mut Network,
    config: &Canopen,
    stop: &AtomicBool,
    seen: &mut Vec<SourceEvent>,
) -> Result<Vec<String>> {
    let mut failures = Vec::new();
    let timeout_ns = config.sdo_timeout_ms * 1_000_000;
    for info in network.nodes.iter_mut().filter(|n| !n.silent) {
        let Some(node) = config.node(info.id) else {
            continue;
        };
        if info.heartbeat_ms() == Some(node.heartbeat_ms) {
            continue;
        }
        let Some((mut dl, req)) = Download::expedited(0x1017, 0, &node.heartbeat_ms.to_le_bytes())
        else {
            continue;
        };
        let id = info.id;
        bus.transmit(&Frame::data(bus.now_ns(), 0, sdo_request_id(id), &req))?;
        let sent = bus.now_ns();
        let outcome = loop {
            if stop.load(Ordering::Relaxed) {
                return Err(Error::SocketCan(
                    "stopped while configuring the CANopen nodes".into(),
                ));
            }
            if bus.now_ns().saturating_sub(sent) > timeout_ns {
                let abort = sdo::abort_frame(0x1017, 0, sdo::abort::TIMEOUT);
                bus.transmit(&Frame::data(bus.now_ns(), 0, sdo_request_id(id), &abort))?;
                break Err(format!(
                    "no SDO response within {} ms",
                    config.sdo_timeout_ms
                ));
            }
            let Some(event) = bus.next_event()? else {
                break Err("the bus ended".to_owned());
            };
            let step = match &event {
                SourceEvent::Frame(f)
                    if Cob::of(f.id, f.extended) == Some(Cob::SdoResponse(id)) =>
                {
                    Some(dl.on_response(f.payload()))
                }
                _ => None,
            };
            seen.push(event);
            match step {
                None | Some(Step::Send(_)) => {}
                Some(Step::Done(_)) => break Ok(()),
                Some(Step::Aborted(code)) => {
                    break Err(format!("SDO abort 0x{code:08X}: {}", sdo::abort_text(code)));
                }
                Some(Step::Failed { reason, abort }) => {
                    bus.transmit(&Frame::data(bus.now_ns(), 0, sdo_request_id(id), &abort))?;
                    break Err(reason);
                }
            }
        };
        match outcome {
            Ok(()) => info.set_heartbeat_ms(node.heartbeat_ms),
            Err(why) => failures.push(format!(
                "node {id}: writing 0x1017 (producer heartbeat time) = {} ms failed: {why}",
                node.heartbeat_ms
            )),
        }
    }
    Ok(failures)
}

/// The recording source of a CANopen bus: the events of [`survey`] first, then the bus,
/// with the nodes started and watched.
pub struct CanopenSource<B: Bus> {
    bus: B,
    watch: Watch,
    started: bool,
    pending: VecDeque<SourceEvent>,
    actions: Vec<Action>,
}

impl<B: Bus> CanopenSource<B> {
    /// The source over `bus` after [`survey`] (`seen`: the events it returned).
    pub fn new(bus: B, config: &Canopen, network: &Network, seen: Vec<SourceEvent>) -> Self {
        CanopenSource {
            bus,
            watch: Watch::new(config, network, 0),
            started: false,
            pending: seen.into(),
            actions: Vec::new(),
        }
    }

    /// The watch (its counters, for the `acquisition` metadata).
    pub fn watch(&self) -> &Watch {
        &self.watch
    }

    /// The bus.
    pub fn bus(&self) -> &B {
        &self.bus
    }

    fn act(&mut self) -> Result<()> {
        let now = self.bus.now_ns();
        for a in self.actions.drain(..) {
            match a {
                Action::Send(f) => self.bus.transmit(&f)?,
                Action::Event(message) => self.pending.push_back(SourceEvent::Notice {
                    t_ns: now,
                    iface: 0,
                    message,
                }),
            }
        }
        Ok(())
    }
}

impl<B: Bus> Source for CanopenSource<B> {
    fn next_event(&mut self) -> Result<Option<SourceEvent>> {
        if let Some(e) = self.pending.pop_front() {
            return Ok(Some(e));
        }
        if !self.started {
            self.started = true;
            let now = self.bus.now_ns();
            self.watch.start(now, &mut self.actions);
            self.act()?;
            if let Some(e) = self.pending.pop_front() {
                return Ok(Some(e));
            }
        }
        let event = self.bus.next_event()?;
        let now = self.bus.now_ns();
        if let Some(SourceEvent::Frame(f)) = &event {
            self.watch.on_frame(f, now, &mut self.actions);
        }
        self.watch.on_time(now, &mut self.actions);
        self.act()?;
        match event {
            Some(e) => Ok(Some(e)),
            None => Ok(self.pending.pop_front()),
        }
    }

    fn position(&self) -> u64 {
        self.bus.position()
    }

    fn acquisition(&self) -> Option<BTreeMap<String, String>> {
        Some(self.watch.metadata())
    }
}

/// SocketCAN interfaces as a [`Bus`]: frames are received on all, sent on the first.
pub struct SocketCanBus {
    source: SocketCanSource,
    sender: SocketCanSender,
}

impl SocketCanBus {
    /// Receives on `source`, sends with `sender`.
    pub fn new(source: SocketCanSource, sender: SocketCanSender) -> SocketCanBus {
        SocketCanBus { source, sender }
    }
}

impl Source for SocketCanBus {
    fn next_event(&mut self) -> Result<Option<SourceEvent>> {
        self.source.next_event()
    }
}

impl Bus for SocketCanBus {
    fn transmit(&mut self, frame: &Frame) -> Result<()> {
        self.sender.send(frame)
    }

    fn now_ns(&self) -> u64 {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64)
    }
}

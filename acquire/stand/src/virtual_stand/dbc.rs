//! The DBC virtual stand: every role in a message of the stand's DBC, sent at the DBC's
//! rates (see the module above for what is sent).

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use hydrobench_model::noise::Rng;
use hydrobench_model::trace::{self, Trace};

use crate::{Error, Result};
use hydrobench_can::decode::{Decoder, MessageInfo, Mux};
use hydrobench_can::encode::{self, Marker};
use hydrobench_can::frame::Frame;
use hydrobench_can::source::{Source, SourceEvent};
use hydrobench_can::stand::Role;

use super::fault::InjectedFault;

/// Transmit phase between consecutive DBC messages \[ns\].
pub const PHASE_STEP_NS: u64 = 100_000;
/// Default start of the virtual run: 2027-01-15 08:00:00 UTC \[ns since the Unix epoch\].
pub const DEFAULT_START_NS: u64 = 1_800_000_000_000_000_000;

/// How the virtual stand behaves.
#[derive(Debug, Clone, PartialEq)]
pub struct VirtualStandOptions {
    /// Seed of the noise generator.
    pub seed: u64,
    /// Standard deviation of the sensor noise per role, in the role's column unit (MPa,
    /// rad, %, degC); roles not in the map get none.
    pub noise: BTreeMap<Role, f64>,
    /// Time of the trace's `t_s = 0` \[ns since the Unix epoch\]. Keep it a multiple of
    /// 1000 so that candump logs (microseconds) hold the times exactly.
    pub start_ns: u64,
    /// Sleep until each frame's time (a live fake bench) instead of running flat out.
    pub realtime: bool,
    /// Interface name announced for the frames.
    pub iface: String,
    /// The DBC text (default: the repository's `data/stand.dbc`).
    pub dbc: String,
    /// The `stand.toml` text (default: the repository's `data/stand.toml`).
    pub stand_toml: String,
    /// Sensor faults to inject (none by default).
    pub faults: Vec<InjectedFault>,
    /// DBC messages the stand does not send (none by default; the virtual CANopen stand
    /// leaves out those whose roles its transmitters measure).
    pub omit_messages: Vec<String>,
    /// A transducer zero error per role, in the column unit, added to what its
    /// transmitter sends before the noise (none by default): `sim --sensor-offset`.
    pub sensor_offset: BTreeMap<Role, f64>,
    /// A depressurised window before the trace's `t_s = 0` \[ms\] (0 by default): the
    /// pump off, the valve closed, every pressure at 0 gauge (plus its offset and noise),
    /// the angle and the oil temperature held at their first values; where a tare measures
    /// the zeros. Its frames start `pre_run_ms` before [`VirtualStandOptions::start_ns`].
    pub pre_run_ms: u64,
}

/// The transducer OK bits of stand.dbc's `SensorStatus` (bits 0..3) and the `Fault_*`
/// flags of `StandStatus`, by role.
const STATUS_BITS: [(Role, u32, &str); 5] = [
    (Role::PPiston, 0, "Fault_Piston"),
    (Role::PRod, 1, "Fault_Rod"),
    (Role::PAccumulator, 2, "Fault_Accumulator"),
    (Role::PPump, 3, "Fault_Pump"),
    (Role::Phi, 4, "Fault_Angle"),
];

impl VirtualStandOptions {
    /// The default noise: 0.02 MPa on every pressure, 0.05 deg on the angle, 0.05 degC on
    /// the oil temperature, none on the valve command (a set point, not a measurement).
    pub fn default_noise() -> BTreeMap<Role, f64> {
        let mut m = BTreeMap::new();
        for r in [Role::PPiston, Role::PRod, Role::PAccumulator, Role::PPump] {
            m.insert(r, 0.02);
        }
        m.insert(Role::Phi, 0.05_f64.to_radians());
        m.insert(Role::TOil, 0.05);
        m
    }
}

impl Default for VirtualStandOptions {
    fn default() -> Self {
        VirtualStandOptions {
            seed: 1,
            noise: VirtualStandOptions::default_noise(),
            start_ns: DEFAULT_START_NS,
            realtime: false,
            iface: "can0".into(),
            dbc: hydrobench_can::STAND_DBC.into(),
            stand_toml: hydrobench_can::STAND_TOML.into(),
            faults: Vec::new(),
            omit_messages: Vec::new(),
            sensor_offset: BTreeMap::new(),
            pre_run_ms: 0,
        }
    }
}

/// Where a signal's value comes from.
#[derive(Debug, Clone, Copy)]
enum Feed {
    /// Trace column `col` of the role columns, plus the transducer's zero error `offset`
    /// and noise of standard deviation `sigma`.
    Role {
        col: usize,
        sigma: f64,
        offset: f64,
        role: Role,
    },
    /// `SensorStatus`: the OK bits of the transducers without an active fault.
    SensorStatus,
    /// A `Fault_*` flag: 1 while the role has an active fault.
    FaultFlag(Role),
    /// Not in the trace: J1939 not available.
    Missing,
    /// Rolling counter (frame number modulo 2^size).
    Counter,
    /// Boom angle rate \[deg/s\].
    PhiRate,
    /// The multiplexer switch: the page of this frame.
    Page,
    /// Seconds since the start.
    Uptime,
    /// A constant physical value.
    Constant(f64),
}

#[derive(Debug, Clone)]
struct Plan {
    msg: usize,
    period_ns: u64,
    phase_ns: u64,
    next_k: u64,
    n_frames: u64,
    pages: Vec<u64>,
    feeds: Vec<Feed>,
}

impl Plan {
    /// Time of the next frame from the first frame's tick \[ns\] (the pre-run window
    /// included).
    fn t_rel_ns(&self) -> u64 {
        self.phase_ns + self.next_k * self.period_ns
    }
}

/// Frames of a model run as a stand would send them; see the module documentation.
#[derive(Debug, Clone)]
pub struct VirtualStand {
    messages: Vec<MessageInfo>,
    plans: Vec<Plan>,
    t_s: Vec<f64>,
    /// The trace's role columns used by the plans, and omega (rad/s) when present.
    columns: Vec<Vec<f64>>,
    /// The column of each role the trace has.
    role_columns: BTreeMap<Role, usize>,
    omega: Option<usize>,
    phi: Option<usize>,
    cursor: usize,
    rng: Rng,
    options: VirtualStandOptions,
    announced: bool,
    sent: u64,
    total: u64,
    wall_start: Option<Instant>,
}

impl VirtualStand {
    /// A stand sending `trace` (the shared schema: `t_s` plus the role columns) with the
    /// messages of `decoder`'s DBC. Errors: a trace without time, a time column that is not
    /// increasing, a role column missing on a signal that cannot say "not available".
    pub fn new(
        trace: &Trace,
        decoder: &Decoder,
        options: &VirtualStandOptions,
    ) -> Result<VirtualStand> {
        let t_s = trace.t_s().to_vec();
        if t_s.is_empty() {
            return Err(Error::Recording(
                "virtual stand: the trace has no rows".into(),
            ));
        }
        if let Some(i) = (1..t_s.len())
            .find(|&i| t_s[i].partial_cmp(&t_s[i - 1]) != Some(std::cmp::Ordering::Greater))
        {
            return Err(Error::Recording(format!(
                "virtual stand: trace time is not increasing at row {i}: {} after {}",
                t_s[i],
                t_s[i - 1]
            )));
        }
        if !(t_s[0].is_finite() && t_s[0] >= 0.0) {
            return Err(Error::Recording(format!(
                "virtual stand: the trace starts at t_s = {}, expected >= 0",
                t_s[0]
            )));
        }
        let pre_run_ns = options.pre_run_ms * 1_000_000;
        if pre_run_ns > options.start_ns {
            return Err(Error::Recording(format!(
                "virtual stand: a pre-run window of {} ms before a start at {} ns since the epoch",
                options.pre_run_ms, options.start_ns
            )));
        }
        if let Some((r, v)) = options.sensor_offset.iter().find(|(_, v)| !v.is_finite()) {
            return Err(Error::Recording(format!(
                "virtual stand: sensor offset of {} = {v}: expected a finite number",
                r.key()
            )));
        }
        let t_end_ns = (t_s[t_s.len() - 1] * 1e9).round() as u64 + pre_run_ns;
        let mut columns: Vec<Vec<f64>> = Vec::new();
        let mut column_of = |name: &str| -> Option<usize> {
            let c = trace.column(name)?;
            columns.push(c.to_vec());
            Some(columns.len() - 1)
        };
        let mut by_role: BTreeMap<Role, Option<usize>> = BTreeMap::new();
        for r in Role::ALL {
            by_role.insert(r, column_of(r.column()));
        }
        let omega = column_of(trace::OMEGA_RAD_S);
        let phi = by_role.get(&Role::Phi).copied().flatten();
        let messages = decoder.messages().to_vec();
        let mut plans = Vec::new();
        for (mi, m) in messages.iter().enumerate() {
            let Some(cycle_ms) = m.cycle_ms else {
                continue; // event-driven messages are not sent periodically
            };
            if options.omit_messages.contains(&m.name) {
                continue;
            }
            let mut pages: Vec<u64> = m
                .signals
                .iter()
                .filter_map(|s| match s.mux {
                    Mux::Multiplexed(v) => Some(v),
                    _ => None,
                })
                .collect();
            pages.sort_unstable();
            pages.dedup();
            let mut feeds = Vec::new();
            for s in &m.signals {
                let feed = if let Some(role) = s.role {
                    match by_role.get(&role).copied().flatten() {
                        Some(col) => Feed::Role {
                            col,
                            sigma: options.noise.get(&role).copied().unwrap_or(0.0),
                            offset: options.sensor_offset.get(&role).copied().unwrap_or(0.0),
                            role,
                        },
                        None if encode::has_markers(s) => Feed::Missing,
                        None => {
                            return Err(Error::Recording(format!(
                                "virtual stand: the trace has no column {} for {}.{} and the signal cannot send not-available",
                                role.column(),
                                m.name,
                                s.name
                            )));
                        }
                    }
                } else if s.mux == Mux::Multiplexor {
                    Feed::Page
                } else if s.name.contains("Counter") {
                    Feed::Counter
                } else {
                    match s.name.as_str() {
                        "PhiRate" => Feed::PhiRate,
                        "Uptime" => Feed::Uptime,
                        // stand.dbc: bits 0..3 = piston, rod, accumulator, pump transducer OK
                        "SensorStatus" => Feed::SensorStatus,
                        name if let Some((r, ..)) =
                            STATUS_BITS.iter().find(|(_, _, n)| *n == name) =>
                        {
                            Feed::FaultFlag(*r)
                        }
                        // VAL_ 304 ValveMode 1 "manual" (2 "auto" is also the J1939
                        // error code of a 2-bit signal, so the decoder would flag it)
                        "ValveMode" => Feed::Constant(1.0),
                        "T_Electronics" => Feed::Constant(35.0),
                        "SupplyVoltage" => Feed::Constant(24.0),
                        _ => Feed::Constant(0.0),
                    }
                };
                feeds.push(feed);
            }
            let period_ns = u64::from(cycle_ms) * 1_000_000;
            let phase_ns = mi as u64 * PHASE_STEP_NS;
            let n_frames = if phase_ns > t_end_ns {
                0
            } else {
                (t_end_ns - phase_ns) / period_ns + 1
            };
            plans.push(Plan {
                msg: mi,
                period_ns,
                phase_ns,
                next_k: 0,
                n_frames,
                pages,
                feeds,
            });
        }
        for f in &options.faults {
            let fits = messages
                .iter()
                .flat_map(|m| &m.signals)
                .any(|s| s.role == Some(f.role) && encode::marker_raw(s, f.marker).is_some());
            let ordered = f.from_s.is_finite() && f.to_s.is_finite() && f.from_s < f.to_s;
            if !fits || !ordered {
                return Err(Error::Recording(format!(
                    "virtual stand: fault on {} from {} s to {} s: {}",
                    f.role.key(),
                    f.from_s,
                    f.to_s,
                    if fits {
                        "expected finite times, the end after the start"
                    } else {
                        "no signal of that role can send a J1939 marker"
                    }
                )));
            }
        }
        if plans.is_empty() {
            return Err(Error::Dbc(
                "virtual stand: no message of the DBC has a GenMsgCycleTime".into(),
            ));
        }
        let total = plans.iter().map(|p| p.n_frames).sum();
        let role_columns = by_role
            .into_iter()
            .filter_map(|(r, c)| Some((r, c?)))
            .collect();
        Ok(VirtualStand {
            messages,
            plans,
            t_s,
            columns,
            role_columns,
            omega,
            phi,
            cursor: 0,
            rng: Rng::new(options.seed),
            options: options.clone(),
            announced: false,
            sent: 0,
            total,
            wall_start: None,
        })
    }

    /// Frames this source will send in all.
    pub fn total_frames(&self) -> u64 {
        self.total
    }

    /// Frames sent so far.
    pub fn frames_sent(&self) -> u64 {
        self.sent
    }

    /// Frames each DBC message will send: (message name, count).
    pub fn frames_per_message(&self) -> Vec<(String, u64)> {
        self.plans
            .iter()
            .map(|p| (self.messages[p.msg].name.clone(), p.n_frames))
            .collect()
    }

    /// The time of the frame [`Source::next_event`] sends next \[ns since the Unix
    /// epoch\]; `None` when all are sent.
    pub(crate) fn next_frame_ns(&self) -> Option<u64> {
        self.plans
            .iter()
            .filter(|p| p.next_k < p.n_frames)
            .map(|p| self.options.start_ns - self.options.pre_run_ms * 1_000_000 + p.t_rel_ns())
            .min()
    }

    /// The trace's end \[s\].
    pub(crate) fn end_s(&self) -> f64 {
        self.t_s[self.t_s.len() - 1]
    }

    /// What a transducer of `role` measures at trace time `t` \[s\] (negative in the
    /// pre-run window), as the DBC messages' transducers do: the column interpolated (a
    /// pressure 0 gauge in the pre-run window, others held at their first value), plus the
    /// role's zero error and noise (column unit); `None` when the trace lacks the role.
    pub(crate) fn measure(&mut self, role: Role, t: f64) -> Option<f64> {
        let col = *self.role_columns.get(&role)?;
        let sigma = self.options.noise.get(&role).copied().unwrap_or(0.0);
        let mut v = if t < 0.0 && role.column_unit() == "MPa" {
            0.0
        } else {
            self.at(col, t.max(0.0))
        };
        v += self
            .options
            .sensor_offset
            .get(&role)
            .copied()
            .unwrap_or(0.0);
        if sigma > 0.0 {
            v += sigma * self.rng.normal();
        }
        Some(v)
    }

    /// Linear interpolation of column `col` at `t` \[s\] (held at the ends).
    fn at(&mut self, col: usize, t: f64) -> f64 {
        let ts = &self.t_s;
        while self.cursor > 0 && ts[self.cursor] > t {
            self.cursor -= 1;
        }
        while self.cursor + 1 < ts.len() && ts[self.cursor + 1] <= t {
            self.cursor += 1;
        }
        let i = self.cursor;
        let v = &self.columns[col];
        if i + 1 >= ts.len() || t <= ts[i] {
            return v[i];
        }
        let w = (t - ts[i]) / (ts[i + 1] - ts[i]);
        v[i] + w * (v[i + 1] - v[i])
    }

    fn phi_rate_deg_s(&mut self, t: f64) -> f64 {
        if let Some(c) = self.omega {
            return self.at(c, t).to_degrees();
        }
        let Some(c) = self.phi else { return 0.0 };
        if self.t_s.len() < 2 {
            return 0.0;
        }
        self.at(c, t); // moves the cursor to t
        let i = self.cursor.min(self.t_s.len() - 2);
        let v = &self.columns[c];
        ((v[i + 1] - v[i]) / (self.t_s[i + 1] - self.t_s[i])).to_degrees()
    }

    fn build(&mut self, p: usize) -> Frame {
        let (msg, k, t_rel_ns, page) = {
            let plan = &self.plans[p];
            let page = (!plan.pages.is_empty())
                .then(|| plan.pages[(plan.next_k % plan.pages.len() as u64) as usize]);
            (plan.msg, plan.next_k, plan.t_rel_ns(), page)
        };
        // trace time (negative in the pre-run window)
        let t = (t_rel_ns as f64 - (self.options.pre_run_ms * 1_000_000) as f64) / 1e9;
        let pre_run = t < 0.0;
        let len = self.messages[msg].len;
        let mut data = [0u8; 64];
        for si in 0..self.messages[msg].signals.len() {
            let s = &self.messages[msg].signals[si];
            if let Mux::Multiplexed(v) = s.mux
                && page != Some(v)
            {
                continue;
            }
            let feed = self.plans[p].feeds[si];
            let raw = match feed {
                Feed::Role {
                    col,
                    sigma,
                    offset,
                    role,
                } => {
                    if let Some(f) = self.options.faults.iter().find(|f| f.active(role, t))
                        && let Some(raw) = encode::marker_raw(s, f.marker)
                    {
                        raw
                    } else {
                        let mut v = match role {
                            // pump off, system depressurised, valve closed
                            _ if pre_run && role.column_unit() == "MPa" => 0.0,
                            Role::Valve if pre_run => 0.0,
                            // the angle and the oil temperature held at their first values
                            _ => self.at(col, t.max(0.0)),
                        };
                        v += offset;
                        if sigma > 0.0 {
                            v += sigma * self.rng.normal();
                        }
                        encode::raw_for(&self.messages[msg].signals[si], v)
                    }
                }
                Feed::SensorStatus => {
                    let mut bits = 0x0Fu64;
                    for (r, bit, _) in &STATUS_BITS[..4] {
                        if self.options.faults.iter().any(|f| f.active(*r, t)) {
                            bits &= !(1 << bit);
                        }
                    }
                    bits
                }
                Feed::FaultFlag(r) => u64::from(self.options.faults.iter().any(|f| f.active(r, t))),
                Feed::Missing => encode::marker_raw(s, Marker::NotAvailable).unwrap_or(0),
                Feed::Counter => {
                    let m = if s.size >= 64 {
                        u64::MAX
                    } else {
                        (1u64 << s.size) - 1
                    };
                    k & m
                }
                Feed::Page => page.unwrap_or(0),
                Feed::Uptime => encode::raw_for(s, (t_rel_ns / 1_000_000_000) as f64),
                Feed::Constant(v) => encode::raw_for(s, v),
                Feed::PhiRate => {
                    let rate = if pre_run { 0.0 } else { self.phi_rate_deg_s(t) };
                    encode::raw_for(&self.messages[msg].signals[si], rate)
                }
            };
            let s = &self.messages[msg].signals[si];
            // a signal beyond the declared length is left out, as the decoder flags it
            encode::encode_raw(&mut data, len, s, raw);
        }
        let m = &self.messages[msg];
        let t_ns = self.options.start_ns - self.options.pre_run_ms * 1_000_000 + t_rel_ns;
        let mut frame = if len > 8 {
            Frame::fd(t_ns, 0, m.id, &data[..usize::from(len)])
        } else {
            Frame::data(t_ns, 0, m.id, &data[..usize::from(len)])
        };
        frame.extended = m.extended;
        frame
    }

    fn pace(&mut self, t_rel_ns: u64) {
        if !self.options.realtime {
            return;
        }
        let start = *self.wall_start.get_or_insert_with(Instant::now);
        let due = start + Duration::from_nanos(t_rel_ns);
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
    }
}

impl Source for VirtualStand {
    fn next_event(&mut self) -> Result<Option<SourceEvent>> {
        if !self.announced {
            self.announced = true;
            return Ok(Some(SourceEvent::Interface {
                iface: 0,
                name: self.options.iface.clone(),
            }));
        }
        let next = self
            .plans
            .iter()
            .enumerate()
            .filter(|(_, p)| p.next_k < p.n_frames)
            .min_by_key(|(i, p)| (p.t_rel_ns(), *i))
            .map(|(i, _)| i);
        let Some(p) = next else {
            return Ok(None);
        };
        let t_rel = self.plans[p].t_rel_ns();
        self.pace(t_rel);
        let frame = self.build(p);
        self.plans[p].next_k += 1;
        self.sent += 1;
        Ok(Some(SourceEvent::Frame(frame)))
    }

    fn position(&self) -> u64 {
        self.sent
    }
}

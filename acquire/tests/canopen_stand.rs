//! The virtual CANopen stand on the host, in-process: a hand-made trace drives the two
//! transmitters of data/stand-canopen.toml, and a minimal master written here (NMT Start,
//! SDO uploads with `canopen::sdo::Upload`) talks to them through the `Bus` trait. What
//! the frames say is checked byte by byte against CiA 301/404 and the trace.

mod common;

use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;

use hydrobench_acquire::canopen::nmt::Command;
use hydrobench_acquire::canopen::od::Value;
use hydrobench_acquire::canopen::pdo::merge_dbc;
use hydrobench_acquire::canopen::sdo::{Step, Upload};
use hydrobench_acquire::decode::{Decoder, SampleStatus};
use hydrobench_acquire::encode::Marker;
use hydrobench_acquire::frame::Frame;
use hydrobench_acquire::reader::Recording;
use hydrobench_acquire::source::canopen::{CanopenSource, survey};
use hydrobench_acquire::source::{Bus, Source, SourceEvent};
use hydrobench_acquire::stand::{Role, StandConfig};
use hydrobench_model::trace::{self, Trace};
use hydrobench_stand::virtual_stand::{
    BOOT_LEAD_NS, CanopenOptions, CanopenStand, DEFAULT_START_NS, InjectedFault, NodeOutage,
    RESPONSE_NS, VirtualStandOptions, dbc_roles, transmitters_of,
};

/// The stand the transmitters emulate: node 5 (p_piston, p_rod on 0x9130 INTEGER32 in
/// kPa), node 6 (p_accumulator, p_pump on 0x6130 REAL32 in MPa).
const STAND: &str = include_str!("../../data/stand-canopen.toml");

const S: u64 = 1_000_000_000;
const MS: u64 = 1_000_000;
const T0: u64 = DEFAULT_START_NS;

/// 3 s at 10 ms: pressures that are straight lines (so interpolation between the rows
/// is exact and the expected value at any time is the formula), angle, valve, oil.
fn trace() -> Trace {
    let n = 301;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
    let mut tr = Trace::new(t.clone());
    let col = |f: &dyn Fn(f64) -> f64| t.iter().map(|&x| f(x)).collect::<Vec<f64>>();
    tr.set_column(Role::PPiston.column(), col(&|x| 5.0 + 2.0 * x));
    tr.set_column(Role::PRod.column(), col(&|x| 1.234_567 + 0.5 * x));
    tr.set_column(Role::PAccumulator.column(), col(&|x| 12.0 - x));
    tr.set_column(Role::PPump.column(), col(&|x| 20.0 + 0.1 * x));
    tr.set_column(Role::Phi.column(), col(&|x| 0.1 * x));
    tr.set_column(Role::Valve.column(), col(&|_| 50.0));
    tr.set_column(Role::TOil.column(), col(&|_| 40.0));
    assert!(tr.column(trace::P_PISTON_MPA).is_some());
    tr
}

/// The expected pressure of `role` at trace time `t` \[s\] (the formulas above).
fn expected(role: Role, t: f64) -> f64 {
    match role {
        Role::PPiston => 5.0 + 2.0 * t,
        Role::PRod => 1.234_567 + 0.5 * t,
        Role::PAccumulator => 12.0 - t,
        Role::PPump => 20.0 + 0.1 * t,
        _ => f64::NAN,
    }
}

fn stand(faults: Vec<InjectedFault>, outages: Vec<NodeOutage>) -> CanopenStand {
    let config = StandConfig::from_toml_str(STAND).expect("stand");
    let decoder =
        Decoder::new(hydrobench_acquire::STAND_DBC, &dbc_roles(&config)).expect("decoder");
    let options = VirtualStandOptions {
        noise: BTreeMap::new(),
        faults,
        ..VirtualStandOptions::default()
    };
    let canopen = CanopenOptions {
        outages,
        ..CanopenOptions::from_stand(&config).expect("transmitters")
    };
    CanopenStand::new(&trace(), &decoder, &options, &canopen).expect("the CANopen stand")
}

/// A master of the least kind: on each boot-up it reads 0x1018:04 and 0x1008 by SDO,
/// one transfer at a time, then sends NMT Start to the node, but not before
/// `start_after_ns`.
struct Master {
    start_after_ns: u64,
    /// Per node: the uploads still to do, the running one, what was read.
    todo: BTreeMap<u8, Vec<(u16, u8)>>,
    running: BTreeMap<u8, ((u16, u8), Upload)>,
    read: BTreeMap<(u8, u16, u8), Vec<u8>>,
    waiting_start: Vec<u8>,
    /// (time, node) of every NMT Start sent.
    starts: Vec<(u64, u8)>,
}

impl Master {
    fn new(start_after_ns: u64) -> Master {
        Master {
            start_after_ns,
            todo: BTreeMap::new(),
            running: BTreeMap::new(),
            read: BTreeMap::new(),
            waiting_start: Vec::new(),
            starts: Vec::new(),
        }
    }

    fn next_upload(&mut self, bus: &mut CanopenStand, node: u8) {
        let next = self.todo.get_mut(&node).and_then(|t| t.pop());
        match next {
            Some((index, sub)) => {
                let (up, req) = Upload::start(index, sub);
                self.running.insert(node, ((index, sub), up));
                bus.transmit(&Frame::data(0, 0, 0x600 + u32::from(node), &req))
                    .expect("transmit");
            }
            None => self.waiting_start.push(node),
        }
    }

    fn on_frame(&mut self, bus: &mut CanopenStand, f: &Frame) {
        if (0x701..=0x77F).contains(&f.id) && f.payload() == [0x00] {
            let node = (f.id - 0x700) as u8;
            self.todo.insert(node, vec![(0x1008, 0), (0x1018, 4)]);
            self.next_upload(bus, node);
        } else if (0x581..=0x5FF).contains(&f.id) {
            let node = (f.id - 0x580) as u8;
            let Some((what, mut up)) = self.running.remove(&node) else {
                return;
            };
            match up.on_response(f.payload()) {
                Step::Send(req) => {
                    self.running.insert(node, (what, up));
                    bus.transmit(&Frame::data(0, 0, 0x600 + u32::from(node), &req))
                        .expect("transmit");
                }
                Step::Done(data) => {
                    self.read.insert((node, what.0, what.1), data);
                    self.next_upload(bus, node);
                }
                other => panic!("node {node} {what:04X?}: {other:?}"),
            }
        }
        if bus.now_ns() >= self.start_after_ns {
            for node in std::mem::take(&mut self.waiting_start) {
                self.starts.push((bus.now_ns(), node));
                bus.transmit(&Command::Start.frame(0, 0, node))
                    .expect("transmit");
            }
        }
    }
}

/// Every frame of the run, with the master answering as it goes (`None`: nobody).
fn run(bus: &mut CanopenStand, mut master: Option<&mut Master>) -> Vec<Frame> {
    let mut frames = Vec::new();
    let mut interfaces = 0;
    while let Some(e) = bus.next_event().expect("event") {
        match e {
            SourceEvent::Frame(f) => {
                if let Some(m) = master.as_deref_mut() {
                    m.on_frame(bus, &f);
                }
                frames.push(f);
            }
            SourceEvent::Interface { iface, name } => {
                assert_eq!((iface, name.as_str()), (0, "can0"));
                interfaces += 1;
            }
            other => panic!("unexpected {other:?}"),
        }
    }
    assert_eq!(interfaces, 1);
    assert!(bus.next_event().expect("after the end").is_none());
    assert!(
        frames.windows(2).all(|w| w[0].t_ns <= w[1].t_ns),
        "frames in time order"
    );
    frames
}

fn times(frames: &[Frame], id: u32) -> Vec<u64> {
    frames
        .iter()
        .filter(|f| f.id == id)
        .map(|f| f.t_ns)
        .collect()
}

#[test]
fn without_a_master_the_nodes_only_boot_and_send_heartbeats() {
    let mut bus = stand(Vec::new(), Vec::new());
    let frames = run(&mut bus, None);
    // boot-up first: 705#00 at t0 - 0.5 s, 706#00 100 us later, before any other frame
    assert_eq!(frames[0].id, 0x705);
    assert_eq!(
        (frames[0].payload(), frames[0].t_ns),
        (&[0u8][..], T0 - BOOT_LEAD_NS)
    );
    assert_eq!(frames[1].id, 0x706);
    assert_eq!(frames[1].t_ns, T0 - BOOT_LEAD_NS + 100_000);
    for node in [5u32, 6] {
        let hb = times(&frames, 0x700 + node);
        let boot = T0 - BOOT_LEAD_NS + u64::from(node - 5) * 100_000;
        // boot-up + heartbeats at boot + k * 100 ms up to the trace's end (t0 + 3 s):
        // node 5 from t0 - 0.5 s: k = 1..=35; node 6 100 us later: k = 1..=34
        assert_eq!(hb.len(), 1 + 35 - (node as usize - 5), "node {node}");
        for (k, t) in hb.iter().enumerate() {
            assert_eq!(*t, boot + k as u64 * 100 * MS, "node {node} heartbeat {k}");
        }
        assert!(
            frames
                .iter()
                .filter(|f| f.id == 0x700 + node)
                .skip(1)
                .all(|f| f.payload() == [0x7F]),
            "pre-operational heartbeats"
        );
        assert!(
            times(&frames, 0x180 + node).is_empty(),
            "no TPDO without NMT Start"
        );
    }
    // the DBC messages of the DBC roles only, in their slots of stand.dbc (message i at
    // i * 100 us): BoomAngle 0x120 (i = 2) and ValveCommand 0x130 (3) every 10 ms until
    // 3 s: 300 each; ET1_OilCooler (4) every 1 s: 3; no pressure or status message
    let ids: std::collections::BTreeSet<u32> = frames.iter().map(|f| f.id).collect();
    assert!(!ids.contains(&0x101) && !ids.contains(&0x102) && !ids.contains(&0x140));
    assert_eq!(times(&frames, 0x120).len(), 300);
    assert_eq!(times(&frames, 0x130).len(), 300);
    let et1: Vec<&Frame> = frames.iter().filter(|f| f.extended).collect();
    assert_eq!(et1.len(), 3);
    assert_eq!(et1[0].t_ns, T0 + 400_000);
    assert_eq!(frames.len(), 36 + 35 + 300 + 300 + 3);
}

#[test]
fn a_master_reads_identity_starts_the_nodes_and_gets_tpdos_at_1_khz() {
    let mut bus = stand(Vec::new(), Vec::new());
    // start only at trace time 0.7 s: the samples before are not sent
    let start_after = T0 + 700 * MS;
    let mut master = Master::new(start_after);
    let frames = run(&mut bus, Some(&mut master));
    // what SDO read: the configured identity and device names (segmented, 56 and 53
    // bytes)
    assert_eq!(master.read[&(5, 0x1018, 4)], 2_026_005u32.to_le_bytes());
    assert_eq!(master.read[&(6, 0x1018, 4)], 2_026_006u32.to_le_bytes());
    assert_eq!(
        master.read[&(5, 0x1008, 0)],
        b"HB-PT404 2-channel pressure transmitter (INTEGER32, kPa)"
    );
    assert_eq!(
        master.read[&(6, 0x1008, 0)],
        b"HB-PT404 2-channel pressure transmitter (REAL32, MPa)"
    );
    // every request is on the bus (echoed) and answered 0.2 ms later
    for node in [5u32, 6] {
        let req = times(&frames, 0x600 + node);
        let resp = times(&frames, 0x580 + node);
        // 0x1018:04 expedited (1 + 1), 0x1008 56 or 53 bytes: initiate + 8 segments
        assert_eq!(
            (req.len(), resp.len()),
            (1 + 1 + 8, 1 + 1 + 8),
            "node {node}"
        );
        for (q, r) in req.iter().zip(&resp) {
            assert_eq!(r - q, RESPONSE_NS);
        }
    }
    // NMT Start 000#0105 and 000#0106, each once, at the first frame after 0.7 s
    let nmt: Vec<&Frame> = frames.iter().filter(|f| f.id == 0).collect();
    assert_eq!(nmt.len(), 2);
    assert_eq!(nmt[0].payload(), &[0x01, 0x05]);
    assert_eq!(nmt[1].payload(), &[0x01, 0x06]);
    for (node, phase) in [(5u32, 0u64), (6, 100_000)] {
        let start = master
            .starts
            .iter()
            .find(|s| u32::from(s.1) == node)
            .expect("started")
            .0;
        assert!(start >= start_after && start < start_after + MS, "{start}");
        let tpdo: Vec<&Frame> = frames.iter().filter(|f| f.id == 0x180 + node).collect();
        // the first on the first 1 ms tick (+ phase) after the start, then every 1 ms
        // until the trace's end at 3 s
        let first = tpdo[0].t_ns;
        assert!(
            first >= start && first - start < MS,
            "{first} after {start}"
        );
        assert_eq!((first - T0 - phase) % MS, 0);
        assert!(tpdo.windows(2).all(|w| w[1].t_ns - w[0].t_ns == MS));
        // the last tick inside the trace: 3 s (node 5), 2.999 s + 100 us (node 6)
        let last = T0 + 3 * S + phase - MS * u64::from(phase > 0);
        assert_eq!(tpdo.last().map(|f| f.t_ns), Some(last));
        // the heartbeats after the start say operational (0x05)
        let hb: Vec<&Frame> = frames
            .iter()
            .filter(|f| f.id == 0x700 + node && f.t_ns > start)
            .collect();
        assert!(!hb.is_empty() && hb.iter().all(|f| f.payload() == [0x05]));
        // the process values decoded by hand
        for f in &tpdo {
            let t = (f.t_ns - T0) as f64 / 1e9;
            let p = f.payload();
            let (a, b) = if node == 5 {
                // INTEGER32 little-endian, 0.1 kPa: quantisation <= 0.05 kPa = 5e-5 MPa
                let raw = |i: usize| i32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]]);
                let (a, b) = (f64::from(raw(0)) / 1e4, f64::from(raw(4)) / 1e4);
                assert!(
                    (a - expected(Role::PPiston, t)).abs() <= 5e-5 + 1e-12,
                    "{t} {a}"
                );
                assert!(
                    (b - expected(Role::PRod, t)).abs() <= 5e-5 + 1e-12,
                    "{t} {b}"
                );
                (a, b)
            } else {
                // REAL32 in MPa: the trace value rounded to f32 (relative 2^-24)
                let raw = |i: usize| f32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]]);
                let (a, b) = (f64::from(raw(0)), f64::from(raw(4)));
                let ea = expected(Role::PAccumulator, t);
                let eb = expected(Role::PPump, t);
                assert!((a - ea).abs() <= ea * 6e-8 + 1e-12, "{t} {a} {ea}");
                assert!((b - eb).abs() <= eb * 6e-8 + 1e-12, "{t} {b} {eb}");
                (a, b)
            };
            assert_eq!(p.len(), 8);
            let _ = (a, b);
        }
    }
    // node 5's object dictionary holds the last sample: t = 3 s, p_piston = 11 MPa =
    // 11000.0 kPa = 110000 in 0.1 kPa
    let node5 = bus.transmitters().find(|d| d.node() == 5).expect("node 5");
    assert_eq!(node5.od().value(0x9130, 1), Some(&Value::Int(110_000)));
}

#[test]
fn an_outage_stops_the_heartbeat_and_the_node_boots_again() {
    let outage: NodeOutage = "6:1.0..2.0".parse().expect("outage");
    let mut bus = stand(Vec::new(), vec![outage]);
    let mut master = Master::new(0);
    let frames = run(&mut bus, Some(&mut master));
    let hb: Vec<&Frame> = frames.iter().filter(|f| f.id == 0x706).collect();
    let boots: Vec<u64> = hb
        .iter()
        .filter(|f| f.payload() == [0])
        .map(|f| f.t_ns)
        .collect();
    // boot-up at power-up and at the end of the outage (trace time 2.0 s exactly)
    assert_eq!(boots, vec![T0 - BOOT_LEAD_NS + 100_000, T0 + 2 * S]);
    // nothing from node 6 while it has no power
    let silent = |t: u64| (T0 + S..T0 + 2 * S).contains(&t);
    assert!(
        frames
            .iter()
            .all(|f| !(silent(f.t_ns) && (f.id & 0x7F) == 6 && f.id != 0))
    );
    // the last heartbeat before: boot + 14 * 100 ms = t0 + 0.9 s + 100 us; after the
    // boot-up they come every 100 ms again, from t0 + 2.1 s
    let before: Vec<u64> = hb.iter().map(|f| f.t_ns).filter(|&t| t < T0 + S).collect();
    assert_eq!(before.last(), Some(&(T0 + 900 * MS + 100_000)));
    let after: Vec<u64> = hb
        .iter()
        .map(|f| f.t_ns)
        .filter(|&t| t > T0 + 2 * S)
        .collect();
    assert_eq!(after.len(), 10);
    assert!(
        after
            .iter()
            .enumerate()
            .all(|(k, &t)| t == T0 + 2 * S + (k as u64 + 1) * 100 * MS)
    );
    // the master restarted it: a second NMT Start 000#0106, and TPDOs again after it
    let starts6: Vec<u64> = frames
        .iter()
        .filter(|f| f.id == 0 && f.payload() == [1, 6])
        .map(|f| f.t_ns)
        .collect();
    assert_eq!(starts6.len(), 2);
    assert!(starts6[1] > T0 + 2 * S);
    let tpdo = times(&frames, 0x186);
    assert!(tpdo.iter().all(|&t| t < T0 + S || t > starts6[1]));
    assert!(tpdo.iter().any(|&t| t > starts6[1]));
    // node 5 never stopped: one TPDO every 1 ms from t = 0 to 3 s
    assert_eq!(times(&frames, 0x185).len(), 3001);
}

#[test]
fn an_injected_fault_sends_an_emergency_and_its_reset() {
    let faults = vec![
        InjectedFault {
            role: Role::PRod,
            from_s: 1.0,
            to_s: 1.5,
            marker: Marker::Error,
        },
        InjectedFault {
            role: Role::Phi,
            from_s: 0.5,
            to_s: 0.6,
            marker: Marker::Error,
        },
    ];
    let mut bus = stand(faults, Vec::new());
    let mut master = Master::new(0);
    let frames = run(&mut bus, Some(&mut master));
    let emcy: Vec<&Frame> = frames.iter().filter(|f| f.id == 0x085).collect();
    assert_eq!(emcy.len(), 2);
    // 085#0050010200000000 at 1.0 s (device hardware, generic, channel 2), then the
    // error reset 085#0000000200000000 at 1.5 s
    assert_eq!(emcy[0].t_ns, T0 + S);
    assert_eq!(emcy[0].payload(), &[0x00, 0x50, 0x01, 0x02, 0, 0, 0, 0]);
    assert_eq!(emcy[1].t_ns, T0 + 1500 * MS);
    assert_eq!(emcy[1].payload(), &[0, 0, 0, 0x02, 0, 0, 0, 0]);
    assert!(times(&frames, 0x086).is_empty());
    // meanwhile p_rod is 0x7FFFFFFF, p_piston its value
    for f in frames.iter().filter(|f| f.id == 0x185) {
        let p = f.payload();
        let rod = i32::from_le_bytes([p[4], p[5], p[6], p[7]]);
        let faulty = (T0 + S..T0 + 1500 * MS).contains(&f.t_ns);
        assert_eq!(rod == i32::MAX, faulty, "{}", f.t_ns);
    }
    // the angle's fault still goes to its DBC message: Phi (bytes 0..2 Motorola) = 0xFE..
    let phi: Vec<&Frame> = frames
        .iter()
        .filter(|f| f.id == 0x120 && (T0 + 500 * MS..T0 + 600 * MS).contains(&f.t_ns))
        .collect();
    assert_eq!(phi.len(), 10);
    assert!(phi.iter().all(|f| f.payload()[0] == 0xFE));
}

#[test]
fn the_transmitters_are_those_of_stand_canopen_toml() {
    let config = StandConfig::from_toml_str(STAND).expect("stand");
    let nodes = transmitters_of(&config).expect("transmitters");
    type Summary = (u8, u16, Vec<(u32, u8)>, Vec<Option<Role>>);
    let summary: Vec<Summary> = nodes
        .iter()
        .map(|n| {
            let d = &n.device;
            let ch = d.channels.iter().map(|c| (c.unit.0, c.digits)).collect();
            (d.node, d.pv_object, ch, n.roles.clone())
        })
        .collect();
    // stand-canopen.toml: kPa = CiA 303-2 0x03220000 with one decimal, MPa = 0x06220000
    assert_eq!(
        summary,
        vec![
            (
                5,
                0x9130,
                vec![(0x0322_0000, 1), (0x0322_0000, 1)],
                vec![Some(Role::PPiston), Some(Role::PRod)]
            ),
            (
                6,
                0x6130,
                vec![(0x0622_0000, 0), (0x0622_0000, 0)],
                vec![Some(Role::PAccumulator), Some(Role::PPump)]
            ),
        ]
    );
    assert_ne!(nodes[0].device.identity, nodes[1].device.identity);
    // a role in bar cannot be emulated: the error names it
    let bar = STAND.replacen("unit = \"kPa\"", "unit = \"bar\"", 1);
    let config = StandConfig::from_toml_str(&bar).expect("stand");
    let e = transmitters_of(&config).expect_err("bar");
    assert_eq!(
        e.to_string(),
        "stand.toml: virtual CANopen stand: [roles.p_piston] unit \"bar\": the emulated transmitters report Pa, kPa or MPa"
    );
}

/// The recorder's master-lite (survey, then `CanopenSource`) on the virtual bus: every
/// frame decoded with the DBC the survey generated, merged into stand.dbc.
struct Recorded {
    meta: BTreeMap<String, String>,
    notices: Vec<(u64, String)>,
    /// (time, role, value, status) of every role sample.
    samples: Vec<(u64, Role, f64, SampleStatus)>,
    frames: Vec<Frame>,
}

fn record(bus: CanopenStand) -> Recorded {
    let config = StandConfig::from_toml_str(STAND).expect("stand");
    let mut bus = bus;
    let stop = AtomicBool::new(false);
    let (network, seen) = survey(&mut bus, &config, BTreeMap::new(), &stop).expect("survey");
    assert!(network.warnings.is_empty(), "{:?}", network.warnings);
    let dbc = merge_dbc(hydrobench_acquire::STAND_DBC, &network.dbc);
    let decoder = Decoder::new(&dbc, &config).expect("decoder");
    let canopen = config.canopen.clone().expect("[canopen]");
    let mut source = CanopenSource::new(bus, &canopen, &network, seen);
    let mut out = Recorded {
        meta: network.metadata(),
        notices: Vec::new(),
        samples: Vec::new(),
        frames: Vec::new(),
    };
    while let Some(e) = source.next_event().expect("event") {
        match e {
            SourceEvent::Frame(f) => {
                decoder.decode(&f, &mut |s| {
                    if let Some(r) = s.role {
                        out.samples.push((f.t_ns, r, s.value, s.status));
                    }
                });
                out.frames.push(f);
            }
            SourceEvent::Notice { t_ns, message, .. } => out.notices.push((t_ns, message)),
            _ => {}
        }
    }
    out.meta.extend(source.watch().metadata());
    out
}

#[test]
fn the_recorders_master_records_the_virtual_bus_in_mpa() {
    let outage: NodeOutage = "6:1.0..2.0".parse().expect("outage");
    let fault = InjectedFault {
        role: Role::PRod,
        from_s: 0.25,
        to_s: 0.5,
        marker: Marker::Error,
    };
    let rec = record(stand(vec![fault], vec![outage]));
    // identity in the run metadata, as the transmitters were configured
    assert_eq!(rec.meta["canopen.node5.serial_number"], "2026005");
    assert_eq!(rec.meta["canopen.node6.serial_number"], "2026006");
    assert_eq!(rec.meta["canopen.node5.vendor_id"], "0x00484231");
    assert_eq!(
        rec.meta["canopen.node5.device_name"],
        "HB-PT404 2-channel pressure transmitter (INTEGER32, kPa)"
    );
    assert_eq!(rec.meta["canopen.node5.unit.1"], "0x03220000 kPa");
    assert_eq!(
        rec.meta["canopen.node6.tpdo1"],
        "0x186 0x6130:01/32 0x6130:02/32"
    );
    // every pressure decoded in MPa (the column unit), equal to the trace within the
    // quantisation: 0.05 kPa for node 5's integers, f32 rounding for node 6
    let mut n = BTreeMap::new();
    for &(t_ns, role, v, status) in &rec.samples {
        let t = (t_ns - T0) as f64 / 1e9;
        let tol = match role {
            Role::PPiston | Role::PRod => 5e-5 + 1e-9,
            Role::PAccumulator | Role::PPump => 25.0 * 6e-8,
            _ => continue,
        };
        let faulty = role == Role::PRod && (0.25..0.5).contains(&t);
        if faulty {
            // 0x7FFFFFFF * 0.1 kPa = 214748.3647 MPa: outside valid = [0, 40]
            assert_eq!(status, SampleStatus::OutOfRange, "{t}");
        } else {
            assert_eq!(status, SampleStatus::Valid, "{role:?} {t}");
            assert!((v - expected(role, t)).abs() <= tol, "{role:?} at {t}: {v}");
        }
        *n.entry(role).or_insert(0) += 1;
    }
    // node 5 from t = 0 to 3 s: 3001 samples each; node 6 (100 us later: 3000 ticks)
    // missed the 1000 of its outage, restarted by the NMT Start at its boot-up (2.0 s)
    assert_eq!(n[&Role::PPiston], 3001);
    assert_eq!(n[&Role::PRod], 3001);
    assert_eq!(n[&Role::PAccumulator], 2000);
    assert_eq!(n[&Role::PPump], 2000);
    // the events: lost (heartbeat time-out 3 x 100 ms after the last one at 0.9001 s),
    // back with its boot-up, NMT Start again; the emergency and its reset
    let text: Vec<&str> = rec.notices.iter().map(|(_, m)| m.as_str()).collect();
    let lost = rec
        .notices
        .iter()
        .find(|(_, m)| m.starts_with("CANopen node 6 lost"))
        .expect("lost");
    assert!(
        lost.0 > T0 + 1_200_000_000 && lost.0 <= T0 + 1_201_000_000,
        "{lost:?}"
    );
    assert!(
        text.iter()
            .any(|m| m.starts_with("CANopen node 6 is back (boot-up)")),
        "{text:?}"
    );
    assert!(
        text.contains(&"CANopen node 6 booted (boot-up message): NMT Start sent"),
        "{text:?}"
    );
    assert!(
        text.contains(
            &"CANopen node 5 EMCY 0x5000 device hardware (error register 0x01: generic), vendor bytes 02 00 00 00 00"
        ),
        "{text:?}"
    );
    assert!(
        text.iter()
            .any(|m| m.starts_with("CANopen node 5 EMCY 0x0000 error reset")),
        "{text:?}"
    );
    assert_eq!(rec.meta["canopen.node6.lost"], "1");
    assert_eq!(rec.meta["canopen.node6.restarts"], "1");
    assert_eq!(rec.meta["canopen.node5.emergencies"], "2");
    // on the bus: the master's SDO requests and both NMT Starts, and node 6's second one
    let starts: Vec<(u64, &[u8])> = rec
        .frames
        .iter()
        .filter(|f| f.id == 0)
        .map(|f| (f.t_ns, f.payload()))
        .collect();
    assert!(starts.iter().any(|(_, p)| *p == [1, 5]));
    let six: Vec<u64> = starts
        .iter()
        .filter(|(_, p)| *p == [1, 6])
        .map(|s| s.0)
        .collect();
    assert_eq!(six.len(), 2);
    assert!(six[0] < T0 && six[1] == T0 + 2 * S, "{six:?}");
    assert!(rec.frames.iter().any(|f| f.id == 0x605) && rec.frames.iter().any(|f| f.id == 0x606));
}

/// `hydrobench-acquire sim ARGS` in `dir`: (exit code, stderr).
fn sim(dir: &std::path::Path, args: &[&str]) -> (i32, String) {
    let o = common::bin()
        .current_dir(dir)
        .arg("sim")
        .args(args)
        .output()
        .expect("run hydrobench-acquire");
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    (o.status.code().expect("an exit code"), err)
}

#[test]
fn sim_protocol_canopen_records_in_process_and_refuses_what_it_cannot() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    std::fs::write(d.join("stand-canopen.toml"), STAND).expect("stand");
    // the paper's lift, cut to 2 s of model time: a short run
    let lift = include_str!("../../data/scenarios/paper-lift.toml")
        .replace("t_end_s = 10.0", "t_end_s = 2.0");
    std::fs::write(d.join("lift.toml"), lift).expect("scenario");
    let common_args = [
        "--protocol",
        "canopen",
        "--stand",
        "stand-canopen.toml",
        "--scenario",
        "lift.toml",
        "--plant",
        "model",
        "--start",
        "1800000000",
    ];
    let mut args = common_args.to_vec();
    args.extend(["--out", "run.mcap", "--node-outage", "6:0.5..1.0"]);
    let (code, err) = sim(d, &args);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("CANopen node 6: lost 1, restarted 1"), "{err}");
    let rec = Recording::open(d.join("run.mcap")).expect("the recording");
    let run = &rec.metadata["run"];
    assert_eq!(run["canopen.node5.serial_number"], "2026005");
    assert_eq!(run["canopen.node6.serial_number"], "2026006");
    assert_eq!(run["node_outages"], "6:0.5..1");
    // NMT, SDO, heartbeats and EMCY decode by the generated DBC: no id is unknown, and
    // the heartbeats have their channel
    let acq = &rec.metadata["acquisition"];
    assert_eq!(acq["unknown_id_frames"], "0", "{acq:?}");
    assert!(
        rec.channels
            .iter()
            .any(|c| c.topic == "/decoded/N6_Heartbeat" && c.messages > 0)
    );
    // the NMT Starts on the bus: both nodes at the start, node 6 after its boot-up at 1.0 s
    let starts: Vec<(u64, Vec<u8>)> = rec
        .frames
        .iter()
        .filter(|f| f.id == 0)
        .map(|f| (f.t_ns, f.payload().to_vec()))
        .collect();
    let t0 = 1_800_000_000 * S;
    assert_eq!(starts.len(), 3, "{starts:?}");
    assert_eq!(starts[2], (t0 + S, vec![1, 6]));
    let events = rec
        .channels
        .iter()
        .find(|c| c.topic == "/events")
        .map_or(0, |c| c.messages);
    assert!(events >= 3, "{events} events");

    for (extra, needle) in [
        (
            vec!["--candump", "x.log"],
            "--protocol canopen --candump: a CANopen stand needs a master",
        ),
        (
            vec!["--out", "y.mcap", "--realtime"],
            "--live/--realtime with --protocol canopen --out: the in-process bus runs on simulated time",
        ),
        (
            vec!["--out", "y.mcap", "--node-outage", "7:1..2"],
            "--node-outage 7:1..2: no node 7 on the stand (nodes 5, 6)",
        ),
        (
            vec!["--out", "y.mcap", "--node-outage", "6:2..1"],
            "--node-outage \"6:2..1\": 2..1: the end must come after the start",
        ),
    ] {
        let mut args = common_args.to_vec();
        args.extend(extra);
        let (code, err) = sim(d, &args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let (code, err) = sim(d, &["--protocol", "canopen", "--out", "z.mcap"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--protocol canopen: stand file (built in) has no [canopen] section"),
        "{err}"
    );
    let (code, err) = sim(d, &["--out", "z.mcap", "--node-outage", "6:1..2"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--node-outage needs --protocol canopen"),
        "{err}"
    );
    assert!(!d.join("y.mcap").exists() && !d.join("z.mcap").exists() && !d.join("x.log").exists());
}

#[test]
fn a_tare_on_the_virtual_canopen_stand_measures_the_transmitters_zero_errors() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    std::fs::write(d.join("stand-canopen.toml"), STAND).expect("stand");
    let lift = include_str!("../../data/scenarios/paper-lift.toml")
        .replace("t_end_s = 10.0", "t_end_s = 1.0");
    std::fs::write(d.join("lift.toml"), lift).expect("scenario");
    // 2 s depressurised before the run; node 5's p_piston reads 0.15 MPa too high, node 6's
    // p_accumulator 0.3 MPa; noise 0.02 MPa
    let (code, err) = sim(
        d,
        &[
            "--protocol",
            "canopen",
            "--stand",
            "stand-canopen.toml",
            "--scenario",
            "lift.toml",
            "--plant",
            "model",
            "--out",
            "tare.mcap",
            "--pre-run-ms",
            "2000",
            "--sensor-offset",
            "p_piston=0.15",
            "--sensor-offset",
            "p_accumulator=0.3",
            "--tare",
            "p_piston,p_accumulator",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let rec = Recording::open(d.join("tare.mcap")).expect("the recording");
    let tare = &rec.metadata["tare"];
    for (key, offset) in [("p_piston_mpa", 0.15), ("p_accumulator_mpa", 0.3)] {
        let samples: f64 = tare[&format!("tare.{key}.samples")].parse().expect("count");
        let got: f64 = tare[&format!("tare.{key}")].parse().expect("offset");
        // the mean of n samples with SD 0.02: within 5 SD / sqrt(n) of the offset (plus
        // node 5's quantisation, 0.05 kPa)
        let bound = 5.0 * 0.02 / samples.sqrt() + 5e-5;
        assert!(samples >= 1000.0, "{key}: {samples} samples");
        assert!(
            (got - offset).abs() < bound,
            "{key}: {got} vs {offset} (+- {bound})"
        );
    }
}

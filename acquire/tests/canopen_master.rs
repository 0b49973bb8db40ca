//! The CANopen master-lite against a scripted bus of two CiA 404 transmitters (built here
//! from the crate's SDO server and NMT codecs, independently of the virtual stand): the
//! survey reads identity, mapping and units, the generated DBC decodes the TPDOs, the
//! watch starts the nodes, notices a lost node and starts it again when it boots up.

use std::collections::{BTreeMap, VecDeque};
use std::sync::atomic::AtomicBool;

use hydrobench_acquire::canopen::nmt::{Command, State};
use hydrobench_acquire::canopen::od::{Access, DataType, Entry, ObjectDictionary, Value};
use hydrobench_acquire::canopen::sdo::Server;
use hydrobench_acquire::canopen::{self, Cob};
use hydrobench_acquire::decode::Decoder;
use hydrobench_acquire::frame::Frame;
use hydrobench_acquire::source::canopen::{CanopenSource, survey};
use hydrobench_acquire::source::{Bus, Source, SourceEvent};
use hydrobench_acquire::stand::{Role, StandConfig};

struct Device {
    id: u8,
    od: ObjectDictionary,
    server: Server,
    state: State,
    next_heartbeat_ns: u64,
    /// Silent from .0 to .1 [ns], then boots up.
    outage: Option<(u64, u64)>,
    down: bool,
}

fn entry(od: &mut ObjectDictionary, index: u16, sub: u8, t: DataType, v: Value) {
    let e = Entry {
        name: format!("0x{index:04X}:{sub:02X}"),
        data_type: t,
        access: Access::ReadOnly,
        pdo_mappable: false,
        value: Some(v),
    };
    od.insert(index, sub, e);
}

impl Device {
    fn new(id: u8, serial: u32, pv: (u16, DataType, u32, u8)) -> Device {
        let mut od = ObjectDictionary::default();
        let u = |v: u64| Value::UInt(v);
        entry(&mut od, 0x1000, 0, DataType::UNSIGNED32, u(0x0004_0194));
        entry(
            &mut od,
            0x1008,
            0,
            DataType::VISIBLE_STRING,
            Value::Text(format!("scripted PT node {id}")),
        );
        entry(&mut od, 0x1017, 0, DataType::UNSIGNED16, u(100));
        for (sub, v) in [
            (1, 0x0000_4842),
            (2, 0x0000_0404),
            (3, 0x0001_0002),
            (4, serial),
        ] {
            entry(&mut od, 0x1018, sub, DataType::UNSIGNED32, u(u64::from(v)));
        }
        let (index, t, unit, digits) = pv;
        entry(
            &mut od,
            0x1800,
            1,
            DataType::UNSIGNED32,
            u(u64::from(canopen::tpdo_id(1, id))),
        );
        entry(&mut od, 0x1800, 2, DataType::UNSIGNED8, u(0xFE));
        entry(&mut od, 0x1A00, 0, DataType::UNSIGNED8, u(2));
        let bits = t.bits().unwrap_or(0);
        for ch in 1..=2u8 {
            let map = u64::from(index) << 16 | u64::from(ch) << 8 | u64::from(bits);
            entry(&mut od, 0x1A00, ch, DataType::UNSIGNED32, u(map));
            entry(
                &mut od,
                0x6131,
                ch,
                DataType::UNSIGNED32,
                u(u64::from(unit)),
            );
            entry(
                &mut od,
                0x6132,
                ch,
                DataType::UNSIGNED8,
                u(u64::from(digits)),
            );
        }
        // no 0x1801: the TPDO scan ends with its abort
        Device {
            id,
            od,
            server: Server::new(),
            state: State::PreOperational,
            next_heartbeat_ns: 0,
            outage: None,
            down: false,
        }
    }
}

/// Two devices and a clock: every 1 ms each operational device sends its TPDO1; its
/// heartbeat every 100 ms; SDO answers 0.2 ms after the request.
struct ScriptedBus {
    devices: Vec<Device>,
    now_ns: u64,
    queue: VecDeque<Frame>,
    end_ns: u64,
    sent: Vec<Frame>,
}

const T0: u64 = 1_800_000_000_000_000_000;

impl ScriptedBus {
    fn tick(&mut self) {
        self.now_ns += 1_000_000;
        let now = self.now_ns;
        for d in &mut self.devices {
            if let Some((from, to)) = d.outage {
                if now >= from && now < to {
                    d.down = true;
                    continue;
                }
                if d.down && now >= to {
                    d.down = false;
                    d.state = State::PreOperational;
                    self.queue.push_back(State::BootUp.frame(now, 0, d.id));
                    d.next_heartbeat_ns = now + 100_000_000;
                    continue;
                }
            }
            if d.state == State::Operational {
                // channel k = 1000 * k + t in ms (in the device's unit and digits)
                let ms = ((now - T0) / 1_000_000) as i64;
                let mut payload = Vec::new();
                for k in 1..=2i64 {
                    let v = 1000 * k + ms;
                    let t =
                        d.od.get(0x1A00, 1)
                            .and_then(|e| e.value.as_ref())
                            .and_then(Value::as_u64)
                            .map_or(0, |m| (m >> 16) as u16);
                    let bytes = if t == 0x6130 {
                        (v as f32).to_le_bytes().to_vec()
                    } else {
                        (v as i32).to_le_bytes().to_vec()
                    };
                    payload.extend_from_slice(&bytes);
                }
                self.queue
                    .push_back(Frame::data(now, 0, canopen::tpdo_id(1, d.id), &payload));
            }
            if now >= d.next_heartbeat_ns {
                d.next_heartbeat_ns = now + 100_000_000;
                self.queue.push_back(d.state.frame(now, 0, d.id));
            }
        }
    }
}

impl Source for ScriptedBus {
    fn next_event(&mut self) -> hydrobench_acquire::Result<Option<SourceEvent>> {
        while self.queue.is_empty() {
            if self.now_ns >= self.end_ns {
                return Ok(None);
            }
            self.tick();
        }
        Ok(self.queue.pop_front().map(SourceEvent::Frame))
    }
}

impl Bus for ScriptedBus {
    fn transmit(&mut self, frame: &Frame) -> hydrobench_acquire::Result<()> {
        let now = self.now_ns;
        let f = Frame {
            t_ns: now,
            ..*frame
        };
        self.sent.push(f);
        self.queue.push_back(f);
        match Cob::of(f.id, f.extended) {
            Some(Cob::Nmt) => {
                if let Some((cmd, target)) = Command::parse(&f) {
                    for d in self
                        .devices
                        .iter_mut()
                        .filter(|d| !d.down && Command::addresses(target, d.id))
                    {
                        if cmd == Command::Start {
                            d.state = State::Operational;
                        }
                    }
                }
            }
            Some(Cob::SdoRequest(id)) => {
                if let Some(d) = self.devices.iter_mut().find(|d| d.id == id && !d.down)
                    && let Some(resp) = d.server.on_request(&mut d.od, f.payload())
                {
                    self.queue.push_back(Frame::data(
                        now + 200_000,
                        0,
                        canopen::sdo_response_id(id),
                        &resp,
                    ));
                }
            }
            _ => {}
        }
        Ok(())
    }

    fn now_ns(&self) -> u64 {
        self.now_ns
    }
}

const STAND: &str = "[stand]\nname = \"co\"\n[canopen]\nsdo_timeout_ms = 50\n\
[[canopen.nodes]]\nid = 5\nname = \"boom\"\n[[canopen.nodes]]\nid = 6\n[[canopen.nodes]]\nid = 9\nname = \"absent\"\n\
[roles.p_piston]\nnode = 5\nobject = 0x9130\nsubindex = 1\nunit = \"kPa\"\nvalid = [0.0, 40.0]\n\
[roles.p_rod]\nnode = 5\nobject = 0x9130\nsubindex = 2\nunit = \"kPa\"\nvalid = [0.0, 40.0]\n\
[roles.p_pump]\nnode = 6\nobject = 0x6130\nsubindex = 2\nunit = \"MPa\"\nvalid = [0.0, 40.0]\n";

#[test]
fn survey_decode_watch_and_restart() -> Result<(), Box<dyn std::error::Error>> {
    let stand = StandConfig::from_toml_str(STAND)?;
    let mut six = Device::new(6, 60_006, (0x6130, DataType::REAL32, 0x0622_0000, 0));
    // node 6 drops off from 1.0 s to 1.5 s of the bus's time, then boots up
    six.outage = Some((T0 + 1_000_000_000, T0 + 1_500_000_000));
    let mut bus = ScriptedBus {
        devices: vec![
            Device::new(5, 50_005, (0x9130, DataType::INTEGER32, 0x0322_0000, 1)),
            six,
        ],
        now_ns: T0,
        queue: VecDeque::new(),
        end_ns: T0 + 2_000_000_000,
        sent: Vec::new(),
    };
    let stop = AtomicBool::new(false);
    let (network, seen) = survey(&mut bus, &stand, BTreeMap::new(), &stop)?;
    let meta = network.metadata();
    assert_eq!(meta["canopen.nodes"], "5,6,9");
    assert_eq!(meta["canopen.node5.serial_number"], "50005");
    assert_eq!(meta["canopen.node6.device_name"], "scripted PT node 6");
    assert_eq!(meta["canopen.node5.vendor_id"], "0x00004842");
    assert_eq!(
        meta["canopen.node5.tpdo1"],
        "0x185 0x9130:01/32 0x9130:02/32"
    );
    assert_eq!(meta["canopen.node5.unit.1"], "0x03220000 kPa");
    assert_eq!(meta["canopen.node6.heartbeat_ms"], "100");
    assert!(
        network
            .warnings
            .iter()
            .any(|w| w.contains("node 9 (absent) answered no SDO")),
        "{:?}",
        network.warnings
    );
    // the survey only read: SDO uploads (0x40 initiate, 0x60/0x70 segments) and the
    // client's time-out abort of the absent node, no NMT, no download
    assert!(
        bus.sent
            .iter()
            .all(|f| f.id >= 0x600 && matches!(f.payload()[0], 0x40 | 0x60 | 0x70 | 0x80))
    );
    assert!(!seen.is_empty());

    let decoder = Decoder::new(&network.dbc, &stand)?;
    let config = stand.canopen.clone().ok_or("canopen")?;
    let mut source = CanopenSource::new(bus, &config, &network, seen);
    assert_eq!(source.watch().timeout_ms(6), Some(300));
    let (mut events, mut piston, mut pump) = (Vec::new(), Vec::new(), Vec::new());
    while let Some(e) = source.next_event()? {
        match e {
            SourceEvent::Notice { t_ns, message, .. } => events.push((t_ns, message)),
            SourceEvent::Frame(f) => {
                decoder.decode(&f, &mut |s| match s.role {
                    Some(Role::PPiston) => piston.push((f.t_ns, s.value)),
                    Some(Role::PPump) => pump.push((f.t_ns, s.value)),
                    _ => {}
                });
            }
            _ => {}
        }
    }
    // node 5 ch 1 sends 1000 + t_ms in 0.1 kPa = (100 + t_ms / 10) kPa = 1e-3 (...) MPa
    let (t, v) = piston[10];
    let ms = ((t - T0) / 1_000_000) as f64;
    assert!(
        (v - (1000.0 + ms) * 0.1 * 1e-3).abs() < 1e-12,
        "{v} at {ms} ms"
    );
    // node 6 ch 2: REAL32 MPa = 2000 + t_ms
    let (t, v) = pump[10];
    assert!((v - (2000.0 + ((t - T0) / 1_000_000) as f64)).abs() < 1e-9);
    // no pump values while node 6 was away (1.0 .. 1.5 s)
    assert!(
        pump.iter()
            .all(|(t, _)| *t < T0 + 1_000_000_000 || *t >= T0 + 1_500_000_000)
    );
    let texts: Vec<&str> = events.iter().map(|(_, m)| m.as_str()).collect();
    assert!(
        texts
            .iter()
            .any(|m| m.starts_with("CANopen: NMT Start sent to node 5, 6, 9")),
        "{texts:?}"
    );
    let lost = events
        .iter()
        .find(|(_, m)| m.starts_with("CANopen node 6 lost"))
        .ok_or("lost event")?;
    // the last heartbeat before 1.0 s plus the 300 ms time-out
    assert!(
        lost.0 > T0 + 1_300_000_000 - 100_000_000 && lost.0 <= T0 + 1_400_000_000,
        "{lost:?}"
    );
    assert!(
        texts
            .iter()
            .any(|m| m.starts_with("CANopen node 6 is back (boot-up)")),
        "{texts:?}"
    );
    assert!(
        texts.contains(&"CANopen node 6 booted (boot-up message): NMT Start sent"),
        "{texts:?}"
    );
    let c = &source.watch().counters()[&6];
    assert_eq!((c.lost, c.restarts), (1, 1));
    assert_eq!(source.watch().counters()[&5].lost, 0);
    // node 9 never answered and sends no heartbeat: its time-out is unknown, it is not watched
    assert_eq!(source.watch().timeout_ms(9), None);
    Ok(())
}

#[test]
fn configure_writes_the_heartbeat_time_only_where_it_differs()
-> Result<(), Box<dyn std::error::Error>> {
    use hydrobench_acquire::source::canopen::configure;
    let stand = StandConfig::from_toml_str(
        "[stand]\nname = \"co\"\n[canopen]\n[[canopen.nodes]]\nid = 5\nheartbeat_ms = 50\n[[canopen.nodes]]\nid = 6\nheartbeat_ms = 50\n",
    )?;
    let mut five = Device::new(5, 1, (0x9130, DataType::INTEGER32, 0x0322_0000, 1));
    // node 5: 0x1017 = 0 and writable; node 6 keeps its read-only 100 ms
    if let Some(e) = five.od.entries.get_mut(&(0x1017, 0)) {
        e.access = Access::ReadWrite;
        e.value = Some(Value::UInt(0));
    }
    let mut bus = ScriptedBus {
        devices: vec![
            five,
            Device::new(6, 2, (0x6130, DataType::REAL32, 0x0622_0000, 0)),
        ],
        now_ns: T0,
        queue: VecDeque::new(),
        end_ns: T0 + 1_000_000_000,
        sent: Vec::new(),
    };
    let stop = AtomicBool::new(false);
    let (mut network, mut seen) = survey(&mut bus, &stand, BTreeMap::new(), &stop)?;
    let reads = bus.sent.len();
    let config = stand.canopen.clone().ok_or("canopen")?;
    let failures = configure(&mut bus, &mut network, &config, &stop, &mut seen)?;
    // CiA 301 expedited download of 2 bytes: 2B 17 10 00 32 00 00 00
    let writes: Vec<&Frame> = bus.sent[reads..].iter().collect();
    assert_eq!(writes[0].id, 0x605);
    assert_eq!(writes[0].payload(), &[0x2B, 0x17, 0x10, 0x00, 50, 0, 0, 0]);
    assert_eq!(bus.devices[0].od.value(0x1017, 0), Some(&Value::UInt(50)));
    assert_eq!(network.nodes[0].heartbeat_ms(), Some(50));
    assert_eq!(
        network.metadata()["canopen.node5.configured"],
        "0x1017 = 50 (was 0)"
    );
    // node 6 refuses: its 0x1017 is read-only
    assert_eq!(failures.len(), 1, "{failures:?}");
    assert!(
        failures[0].contains("node 6")
            && failures[0].contains("attempt to write a read only object"),
        "{failures:?}"
    );
    assert_eq!(network.nodes[1].heartbeat_ms(), Some(100));
    Ok(())
}

//! An emulated CiA 404 transmitter (a measuring device with analogue inputs), sans I/O:
//! the virtual CANopen stand runs one per node (`source/virtual_stand/canopen.rs`).
//!
//! What it does, as CiA 301 and CiA 404 devices do:
//!
//! - power-up (and NMT reset node / reset communication): the boot-up message
//!   `0x700 + node [0x00]`, then pre-operational; the object dictionary back to its
//!   defaults (reset communication: only the communication objects 0x1000..0x1FFF);
//! - NMT (`0x000 [cs, node or 0]`): start (operational), stop, enter pre-operational,
//!   reset node, reset communication;
//! - heartbeat every 0x1017 ms (default 100; 0 switches it off) with the state byte,
//!   counted from the boot-up, rescheduled when 0x1017 is written;
//! - an SDO server ([`Server`]) on `0x600 + node` -> `0x580 + node`, in
//!   pre-operational and operational (a stopped node answers no SDO);
//! - TPDO 1 (0x1800 communication, 0x1A00 mapping): only when operational, packed from
//!   the dictionary's own process values with [`DataType::encode`]; an integer process
//!   value is `round(value * 10^digits)` in the channel's unit (0x6131, 0x6132);
//! - an emergency message on a sensor fault: code 0x5000 (device hardware), error register
//!   0x01 (generic), vendor byte 0 = the channel; AI status 0x6150 bit 0 (not valid) and the
//!   process value at its type's maximum meanwhile (outside every valid range); when the
//!   last fault clears, EMCY 0x0000 (error reset) with the register back to 0.
//!
//! The device knows no clock: every call says the time, and what it returns carries that
//! time (the caller adds the bus's latency).

use hydrobench_can::canopen::emcy::Emergency;
use hydrobench_can::canopen::nmt::{Command, State};
use hydrobench_can::canopen::od::{Access, DataType, Entry, ObjectDictionary, PhysicalUnit, Value};
use hydrobench_can::canopen::sdo::Server;
use hydrobench_can::canopen::{Cob, heartbeat_id, tpdo_id, valid_node};
use hydrobench_can::frame::Frame;

/// CiA 404's process-value objects and their types: INTEGER16 (0x7130), INTEGER32
/// (0x9130), REAL32 (0x6130); subindex = channel.
pub fn process_value_type(object: u16) -> Option<DataType> {
    match object {
        0x7130 => Some(DataType::INTEGER16),
        0x9130 => Some(DataType::INTEGER32),
        0x6130 => Some(DataType::REAL32),
        _ => None,
    }
}

/// The emergency code of a sensor fault (CiA 301: 0x50xx device hardware).
pub const SENSOR_FAULT_CODE: u16 = 0x5000;

/// Object 0x1018, identity: four UNSIGNED32.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Identity {
    /// 0x1018:01 vendor id (CiA assigns them).
    pub vendor_id: u32,
    /// 0x1018:02 product code.
    pub product_code: u32,
    /// 0x1018:03 revision number.
    pub revision: u32,
    /// 0x1018:04 serial number.
    pub serial: u32,
}

/// One analogue input channel (subindex `n` of the process value and of 0x6131..0x6150).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel {
    /// The unit of its process value (0x6131:n, CiA 303-2).
    pub unit: PhysicalUnit,
    /// Decimal digits of an integer process value (0x6132:n).
    pub digits: u8,
}

/// What a transmitter is: its node id, identity, process-value object and channels.
#[derive(Debug, Clone, PartialEq)]
pub struct TransmitterConfig {
    /// Node id, 1..=127.
    pub node: u8,
    /// 0x1008 manufacturer device name.
    pub device_name: String,
    /// 0x1009 manufacturer hardware version.
    pub hardware_version: String,
    /// 0x100A manufacturer software version.
    pub software_version: String,
    /// 0x1018.
    pub identity: Identity,
    /// The process-value object its TPDO maps ([`process_value_type`]).
    pub pv_object: u16,
    /// The channels, subindex 1, 2, ...
    pub channels: Vec<Channel>,
    /// 0x1017 producer heartbeat time at power-up \[ms\].
    pub heartbeat_ms: u16,
    /// 0x1800:05 event timer of TPDO 1 \[ms\] (the rate the stand samples at).
    pub event_timer_ms: u16,
}

impl TransmitterConfig {
    /// Checks what the device can emulate: a node id, a CiA 404 process value, 1..=8
    /// channels that fit one 8-byte TPDO.
    pub fn check(&self) -> Result<DataType, String> {
        if !valid_node(u32::from(self.node)) {
            return Err(format!("node id {}: expected 1..=127", self.node));
        }
        let t = process_value_type(self.pv_object).ok_or_else(|| {
            format!(
                "node {}: object 0x{:04X} is not a CiA 404 process value (0x6130 REAL32, 0x7130 INTEGER16, 0x9130 INTEGER32)",
                self.node, self.pv_object
            )
        })?;
        let bits = t.bits().unwrap_or(32) as usize;
        if self.channels.is_empty() || self.channels.len() * bits > 64 {
            return Err(format!(
                "node {}: {} channels of {} do not fit one 8-byte TPDO",
                self.node,
                self.channels.len(),
                t.name()
            ));
        }
        Ok(t)
    }
}

fn entry(name: &str, data_type: DataType, access: Access, value: Value) -> Entry {
    Entry {
        name: name.into(),
        data_type,
        access,
        pdo_mappable: false,
        value: Some(value),
    }
}

/// The object dictionary of `config` at power-up.
pub fn object_dictionary(config: &TransmitterConfig, pv_type: DataType) -> ObjectDictionary {
    use Access::{Const, ReadOnly, ReadWrite};
    let u8_ = DataType::UNSIGNED8;
    let u16_ = DataType::UNSIGNED16;
    let u32_ = DataType::UNSIGNED32;
    let text = DataType::VISIBLE_STRING;
    let n = config.channels.len() as u64;
    let mut od = ObjectDictionary::default();
    // CiA 404 device type: profile 404 (0x0194), additional information 0x0002 (analogue
    // input).
    od.insert(
        0x1000,
        0,
        entry("Device type", u32_, ReadOnly, Value::UInt(0x0002_0194)),
    );
    od.insert(
        0x1001,
        0,
        entry("Error register", u8_, ReadOnly, Value::UInt(0)),
    );
    let strings = [
        (0x1008, "Manufacturer device name", &config.device_name),
        (
            0x1009,
            "Manufacturer hardware version",
            &config.hardware_version,
        ),
        (
            0x100A,
            "Manufacturer software version",
            &config.software_version,
        ),
    ];
    for (index, name, s) in strings {
        od.insert(index, 0, entry(name, text, Const, Value::Text(s.clone())));
    }
    od.insert(
        0x1017,
        0,
        entry(
            "Producer heartbeat time",
            u16_,
            ReadWrite,
            Value::UInt(u64::from(config.heartbeat_ms)),
        ),
    );
    let id = config.identity;
    od.insert(
        0x1018,
        0,
        entry("Identity object", u8_, Const, Value::UInt(4)),
    );
    let subs = [
        (1, "Vendor-ID", id.vendor_id),
        (2, "Product code", id.product_code),
        (3, "Revision number", id.revision),
        (4, "Serial number", id.serial),
    ];
    for (sub, name, v) in subs {
        od.insert(
            0x1018,
            sub,
            entry(name, u32_, ReadOnly, Value::UInt(v.into())),
        );
    }
    od.insert(
        0x1800,
        0,
        entry("TPDO 1 communication parameter", u8_, Const, Value::UInt(5)),
    );
    od.insert(
        0x1800,
        1,
        entry(
            "COB-ID used by TPDO",
            u32_,
            ReadOnly,
            Value::UInt(tpdo_id(1, config.node).into()),
        ),
    );
    od.insert(
        0x1800,
        2,
        entry("Transmission type", u8_, ReadOnly, Value::UInt(0xFE)),
    );
    od.insert(
        0x1800,
        5,
        entry(
            "Event timer",
            u16_,
            ReadOnly,
            Value::UInt(config.event_timer_ms.into()),
        ),
    );
    od.insert(
        0x1A00,
        0,
        entry("TPDO 1 mapping parameter", u8_, ReadOnly, Value::UInt(n)),
    );
    let bits = u64::from(pv_type.bits().unwrap_or(32));
    for ch in 1..=n {
        let mapping = u64::from(config.pv_object) << 16 | ch << 8 | bits;
        od.insert(
            0x1A00,
            ch as u8,
            entry(
                &format!("Mapping entry {ch}"),
                u32_,
                ReadOnly,
                Value::UInt(mapping),
            ),
        );
    }
    let pv_zero = if pv_type.is_float() {
        Value::Real(0.0)
    } else {
        Value::Int(0)
    };
    let per_channel: [(u16, &str, DataType, Access); 4] = [
        (config.pv_object, "AI input PV", pv_type, ReadOnly),
        (0x6131, "AI physical unit PV", u32_, ReadOnly),
        (0x6132, "AI decimal digits PV", u8_, ReadOnly),
        (0x6150, "AI status", u8_, ReadOnly),
    ];
    for (index, name, t, access) in per_channel {
        od.insert(
            index,
            0,
            entry(&format!("{name} (channels)"), u8_, Const, Value::UInt(n)),
        );
        for (i, ch) in config.channels.iter().enumerate() {
            let value = match index {
                0x6131 => Value::UInt(ch.unit.0.into()),
                0x6132 => Value::UInt(ch.digits.into()),
                0x6150 => Value::UInt(0),
                _ => pv_zero.clone(),
            };
            let mut e = entry(&format!("{name} {}", i + 1), t, access, value);
            e.pdo_mappable = index == config.pv_object;
            od.insert(index, (i + 1) as u8, e);
        }
    }
    od
}

/// An emulated CiA 404 transmitter; see the module documentation.
#[derive(Debug, Clone)]
pub struct Transmitter {
    config: TransmitterConfig,
    pv_type: DataType,
    od: ObjectDictionary,
    sdo: Server,
    /// `None`: no power.
    state: Option<State>,
    next_heartbeat_ns: Option<u64>,
    faults: Vec<bool>,
}

impl Transmitter {
    /// A transmitter without power (call [`Transmitter::power_on`]); the error says what
    /// [`TransmitterConfig::check`] found.
    pub fn new(config: TransmitterConfig) -> Result<Transmitter, String> {
        let pv_type = config.check()?;
        let od = object_dictionary(&config, pv_type);
        let faults = vec![false; config.channels.len()];
        Ok(Transmitter {
            config,
            pv_type,
            od,
            sdo: Server::new(),
            state: None,
            next_heartbeat_ns: None,
            faults,
        })
    }

    /// The node id.
    pub fn node(&self) -> u8 {
        self.config.node
    }

    /// What it was built from.
    pub fn config(&self) -> &TransmitterConfig {
        &self.config
    }

    /// Its object dictionary now.
    pub fn od(&self) -> &ObjectDictionary {
        &self.od
    }

    /// Its NMT state; `None` without power.
    pub fn state(&self) -> Option<State> {
        self.state
    }

    /// When its next heartbeat is due \[ns\]; `None` without power or with 0x1017 = 0.
    pub fn next_heartbeat_ns(&self) -> Option<u64> {
        self.next_heartbeat_ns
    }

    fn heartbeat_period_ns(&self) -> u64 {
        let ms = self
            .od
            .value(0x1017, 0)
            .and_then(Value::as_u64)
            .unwrap_or(0);
        ms * 1_000_000
    }

    /// Boots: the dictionary back to its defaults (`communication_only`: objects
    /// 0x1000..0x1FFF), pre-operational, the boot-up message at `t_ns`.
    fn boot(&mut self, t_ns: u64, communication_only: bool) -> Frame {
        let fresh = object_dictionary(&self.config, self.pv_type);
        if communication_only {
            for (k, e) in fresh.entries.into_iter().filter(|(k, _)| k.0 < 0x2000) {
                self.od.entries.insert(k, e);
            }
        } else {
            self.od = fresh;
            // the sensors do not heal by a reset
            for (i, on) in self.faults.clone().into_iter().enumerate() {
                self.mark_fault(i, on);
            }
        }
        self.sdo = Server::new();
        self.state = Some(State::PreOperational);
        let period = self.heartbeat_period_ns();
        self.next_heartbeat_ns = (period > 0).then(|| t_ns + period);
        State::BootUp.frame(t_ns, 0, self.config.node)
    }

    /// Power comes (back): the boot-up message at `t_ns`; every setting written before is
    /// gone.
    pub fn power_on(&mut self, t_ns: u64) -> Frame {
        self.boot(t_ns, false)
    }

    /// Power goes: the device falls silent.
    pub fn power_off(&mut self) {
        self.state = None;
        self.next_heartbeat_ns = None;
    }

    /// The heartbeat due at `t_ns` (call it at [`Transmitter::next_heartbeat_ns`]); the
    /// next one is scheduled one period later.
    pub fn heartbeat(&mut self, t_ns: u64) -> Option<Frame> {
        let state = self.state?;
        let period = self.heartbeat_period_ns();
        self.next_heartbeat_ns = (period > 0).then(|| t_ns + period);
        Some(state.frame(t_ns, 0, self.config.node))
    }

    /// A frame seen on the bus at `t_ns`: NMT commands and SDO requests to this node are
    /// served; the answer (SDO response, or the boot-up after a reset) carries `t_ns`.
    pub fn on_frame(&mut self, frame: &Frame, t_ns: u64) -> Option<Frame> {
        let state = self.state?;
        if frame.kind != hydrobench_can::frame::FrameKind::Data {
            return None;
        }
        match Cob::of(frame.id, frame.extended)? {
            Cob::Nmt => {
                let (command, target) = Command::parse(frame)?;
                if !Command::addresses(target, self.config.node) {
                    return None;
                }
                match command {
                    Command::Start => self.state = Some(State::Operational),
                    Command::Stop => self.state = Some(State::Stopped),
                    Command::EnterPreOperational => self.state = Some(State::PreOperational),
                    Command::ResetNode => return Some(self.boot(t_ns, false)),
                    Command::ResetCommunication => return Some(self.boot(t_ns, true)),
                }
                None
            }
            Cob::SdoRequest(node) if node == self.config.node => {
                if state == State::Stopped {
                    return None;
                }
                let heartbeat = self.od.value(0x1017, 0).cloned();
                let response = self.sdo.on_request(&mut self.od, frame.payload())?;
                if self.od.value(0x1017, 0).cloned() != heartbeat {
                    let period = self.heartbeat_period_ns();
                    self.next_heartbeat_ns = (period > 0).then(|| t_ns + period);
                }
                Some(Frame::data(
                    t_ns,
                    0,
                    hydrobench_can::canopen::sdo_response_id(self.config.node),
                    &response,
                ))
            }
            _ => None,
        }
    }

    /// The channels' values at `t_ns`, in each channel's unit (0x6131): written into the
    /// process values (a channel with a fault keeps its marker), then TPDO 1 when
    /// operational. `values` shorter than the channels leave the rest unchanged.
    pub fn sample(&mut self, t_ns: u64, values: &[f64]) -> Option<Frame> {
        self.state?;
        for (i, v) in values.iter().enumerate().take(self.config.channels.len()) {
            if self.faults[i] {
                continue;
            }
            let digits = self.config.channels[i].digits;
            let value = self.pv_value(*v * 10f64.powi(i32::from(digits)));
            if let Some(e) = self
                .od
                .entries
                .get_mut(&(self.config.pv_object, i as u8 + 1))
            {
                e.value = Some(value);
            }
        }
        if self.state != Some(State::Operational) {
            return None;
        }
        self.tpdo(t_ns)
    }

    /// A process value of the device's type from a number in units of 10^-digits
    /// (integers rounded and held inside the type's range).
    fn pv_value(&self, scaled: f64) -> Value {
        if self.pv_type.is_float() {
            return Value::Real(scaled);
        }
        let bits = self.pv_type.bits().unwrap_or(32);
        let max = ((1i64 << (bits - 1)) - 1) as f64;
        Value::Int(scaled.round().clamp(-max - 1.0, max) as i64)
    }

    /// TPDO 1 as the mapping 0x1A00 packs it from the dictionary; `None` when its COB-ID
    /// is marked invalid (bit 31) or the mapping names what the device cannot send.
    pub fn tpdo(&self, t_ns: u64) -> Option<Frame> {
        let cob = self.od.value(0x1800, 1)?.as_u64()? as u32;
        if cob & 0x8000_0000 != 0 {
            return None;
        }
        let n = self.od.value(0x1A00, 0)?.as_u64()?;
        let mut data = Vec::with_capacity(8);
        for sub in 1..=n {
            let m = self.od.value(0x1A00, sub as u8)?.as_u64()? as u32;
            let (index, s, bits) = ((m >> 16) as u16, (m >> 8) as u8, m & 0xFF);
            let e = self.od.get(index, s)?;
            let bytes = e.data_type.encode(e.value.as_ref()?)?;
            data.extend_from_slice(bytes.get(..(bits / 8) as usize)?);
        }
        (data.len() <= 8).then(|| Frame::data(t_ns, 0, cob & 0x7FF, &data))
    }

    fn mark_fault(&mut self, i: usize, on: bool) {
        let object = self.config.pv_object;
        let sub = i as u8 + 1;
        if let Some(e) = self.od.entries.get_mut(&(0x6150, sub)) {
            e.value = Some(Value::UInt(u64::from(on)));
        }
        if on {
            let max = match self.pv_type {
                DataType::REAL32 => Value::Real(f64::from(f32::MAX)),
                t => Value::Int((1i64 << (t.bits().unwrap_or(32) - 1)) - 1),
            };
            if let Some(e) = self.od.entries.get_mut(&(object, sub)) {
                e.value = Some(max);
            }
        }
        let register = u64::from(self.faults.iter().any(|&f| f));
        if let Some(e) = self.od.entries.get_mut(&(0x1001, 0)) {
            e.value = Some(Value::UInt(register));
        }
    }

    /// A sensor fault on channel `index` (0-based) starts (`on`) or ends at `t_ns`: the
    /// emergency message, when the device sends one (powered, not stopped, and the
    /// fault's state changed). The error reset (code 0) follows the last fault's end.
    pub fn set_fault(&mut self, index: usize, on: bool, t_ns: u64) -> Option<Frame> {
        if *self.faults.get(index)? == on {
            return None;
        }
        self.faults[index] = on;
        self.mark_fault(index, on);
        let state = self.state?;
        if state == State::Stopped {
            return None;
        }
        let any = self.faults.iter().any(|&f| f);
        let emcy = if on {
            Emergency {
                node: self.config.node,
                code: SENSOR_FAULT_CODE,
                register: 0x01,
                vendor: [index as u8 + 1, 0, 0, 0, 0],
            }
        } else if !any {
            Emergency {
                node: self.config.node,
                code: 0x0000,
                register: 0x00,
                vendor: [index as u8 + 1, 0, 0, 0, 0],
            }
        } else {
            return None;
        };
        Some(Frame::data(
            t_ns,
            0,
            hydrobench_can::canopen::emcy_id(self.config.node),
            &emcy.payload(),
        ))
    }

    /// The error-control id of this node (0x700 + node).
    pub fn heartbeat_id(&self) -> u32 {
        heartbeat_id(self.config.node)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hydrobench_can::canopen::nmt::parse_heartbeat;
    use hydrobench_can::canopen::sdo::{Step, Upload};

    /// Node 5 of data/stand-canopen.toml: two INTEGER32 channels in kPa, one decimal.
    fn node5() -> Transmitter {
        let kpa = Channel {
            unit: PhysicalUnit(0x0322_0000),
            digits: 1,
        };
        Transmitter::new(TransmitterConfig {
            node: 5,
            device_name: "HB-PT404 dual pressure transmitter".into(),
            hardware_version: "B".into(),
            software_version: "1.4.2".into(),
            identity: Identity {
                vendor_id: 0x0000_0A5E,
                product_code: 0x0404_0002,
                revision: 0x0001_0004,
                serial: 1_810_305,
            },
            pv_object: 0x9130,
            channels: vec![kpa, kpa],
            heartbeat_ms: 100,
            event_timer_ms: 1,
        })
        .expect("a valid transmitter")
    }

    fn upload(dev: &mut Transmitter, index: u16, sub: u8, t: u64) -> Vec<u8> {
        let (mut up, mut req) = Upload::start(index, sub);
        loop {
            let f = Frame::data(t, 0, 0x605, &req);
            let resp = dev.on_frame(&f, t).expect("an SDO response");
            assert_eq!(resp.id, 0x585);
            match up.on_response(resp.payload()) {
                Step::Send(next) => req = next,
                Step::Done(data) => return data,
                other => panic!("upload of {index:04X}:{sub}: {other:?}"),
            }
        }
    }

    #[test]
    fn boots_pre_operational_and_starts_on_nmt_start() {
        let mut dev = node5();
        assert_eq!(dev.state(), None);
        let boot = dev.power_on(1_000);
        // 705#00: the boot-up message
        assert_eq!((boot.id, boot.payload()), (0x705, &[0x00][..]));
        assert_eq!(dev.next_heartbeat_ns(), Some(1_000 + 100_000_000));
        let hb = dev.heartbeat(100_001_000).expect("powered");
        assert_eq!(parse_heartbeat(&hb), Some((5, State::PreOperational)));
        assert_eq!(dev.next_heartbeat_ns(), Some(200_001_000));
        // pre-operational: values are taken, no TPDO
        assert_eq!(dev.sample(2_000, &[1234.56, 0.0]), None);
        // NMT start to node 6 does nothing, to all nodes (0) starts it
        assert_eq!(dev.on_frame(&Command::Start.frame(0, 0, 6), 3_000), None);
        assert_eq!(dev.state(), Some(State::PreOperational));
        assert_eq!(dev.on_frame(&Command::Start.frame(0, 0, 0), 3_000), None);
        assert_eq!(dev.state(), Some(State::Operational));
        // 1234.56 kPa with one decimal -> 12346 = 0x0000303A; -0.04 -> -0 = 0
        let pdo = dev.sample(4_000, &[1234.56, -0.04]).expect("operational");
        assert_eq!(pdo.id, 0x185);
        assert_eq!(pdo.payload(), &[0x3A, 0x30, 0, 0, 0, 0, 0, 0]);
        assert_eq!(pdo.t_ns, 4_000);
        let pdo = dev.sample(5_000, &[-1.0, 40_000.0]).expect("operational");
        // -10 = 0xFFFFFFF6; 400000 = 0x00061A80
        assert_eq!(
            pdo.payload(),
            &[0xF6, 0xFF, 0xFF, 0xFF, 0x80, 0x1A, 0x06, 0x00]
        );
        // stop: heartbeat says 0x04, no PDO, no SDO answer
        dev.on_frame(&Command::Stop.frame(0, 0, 5), 6_000);
        assert_eq!(dev.sample(7_000, &[1.0, 1.0]), None);
        let (_, req) = Upload::start(0x1000, 0);
        assert_eq!(dev.on_frame(&Frame::data(0, 0, 0x605, &req), 7_000), None);
        let hb = dev.heartbeat(8_000).expect("powered");
        assert_eq!(hb.payload(), &[0x04]);
        // reset node: boot-up again, pre-operational
        let again = dev
            .on_frame(&Command::ResetNode.frame(0, 0, 5), 9_000)
            .expect("boot-up");
        assert_eq!(
            (again.id, again.payload(), again.t_ns),
            (0x705, &[0][..], 9_000)
        );
        assert_eq!(dev.state(), Some(State::PreOperational));
        dev.power_off();
        assert_eq!((dev.state(), dev.next_heartbeat_ns()), (None, None));
        assert_eq!(dev.heartbeat(10_000), None);
        assert_eq!(dev.on_frame(&Command::Start.frame(0, 0, 5), 10_000), None);
    }

    #[test]
    fn sdo_server_gives_identity_units_and_mapping() {
        let mut dev = node5();
        dev.power_on(0);
        assert_eq!(upload(&mut dev, 0x1018, 4, 1), 1_810_305u32.to_le_bytes());
        assert_eq!(upload(&mut dev, 0x1018, 1, 1), 0x0A5Eu32.to_le_bytes());
        assert_eq!(upload(&mut dev, 0x1000, 0, 1), [0x94, 0x01, 0x02, 0x00]);
        // segmented: 34 bytes
        assert_eq!(
            upload(&mut dev, 0x1008, 0, 1),
            b"HB-PT404 dual pressure transmitter"
        );
        assert_eq!(upload(&mut dev, 0x6131, 2, 1), 0x0322_0000u32.to_le_bytes());
        assert_eq!(upload(&mut dev, 0x6132, 1, 1), [1]);
        assert_eq!(upload(&mut dev, 0x1A00, 0, 1), [2]);
        // 0x9130:02, 32 bits -> 0x91300220
        assert_eq!(upload(&mut dev, 0x1A00, 2, 1), 0x9130_0220u32.to_le_bytes());
        assert_eq!(upload(&mut dev, 0x1800, 1, 1), 0x185u32.to_le_bytes());
        assert_eq!(upload(&mut dev, 0x1800, 2, 1), [0xFE]);
        assert_eq!(upload(&mut dev, 0x1800, 5, 1), 1u16.to_le_bytes());
        assert_eq!(upload(&mut dev, 0x1017, 0, 1), 100u16.to_le_bytes());
        dev.sample(2, &[12.34, 0.0]);
        assert_eq!(upload(&mut dev, 0x9130, 1, 3), 123i32.to_le_bytes());
    }

    #[test]
    fn writing_the_heartbeat_time_reschedules_it_until_a_reset() {
        let mut dev = node5();
        dev.power_on(0);
        // 2B 17 10 00 F4 01: 500 ms
        let req = [0x2B, 0x17, 0x10, 0x00, 0xF4, 0x01, 0, 0];
        let resp = dev
            .on_frame(&Frame::data(0, 0, 0x605, &req), 7_000_000)
            .expect("a response");
        assert_eq!(resp.payload(), &[0x60, 0x17, 0x10, 0, 0, 0, 0, 0]);
        assert_eq!(dev.next_heartbeat_ns(), Some(507_000_000));
        dev.on_frame(&Command::ResetCommunication.frame(0, 0, 5), 8_000_000);
        assert_eq!(dev.next_heartbeat_ns(), Some(108_000_000));
        // read-only objects refuse a write: abort 0x06010002
        let req = [0x23, 0x18, 0x10, 0x04, 1, 0, 0, 0];
        let resp = dev
            .on_frame(&Frame::data(0, 0, 0x605, &req), 1)
            .expect("an abort");
        assert_eq!(
            resp.payload(),
            &[0x80, 0x18, 0x10, 0x04, 0x02, 0x00, 0x01, 0x06]
        );
    }

    #[test]
    fn a_sensor_fault_sends_an_emergency_and_its_reset() {
        let mut dev = node5();
        dev.power_on(0);
        dev.on_frame(&Command::Start.frame(0, 0, 5), 1);
        // 085#0050010200000000: EMCY 0x5000, register 0x01, channel 2
        let e = dev.set_fault(1, true, 10).expect("an EMCY");
        assert_eq!(e.id, 0x085);
        assert_eq!(e.payload(), &[0x00, 0x50, 0x01, 0x02, 0, 0, 0, 0]);
        assert_eq!(dev.set_fault(1, true, 11), None, "no second EMCY");
        assert_eq!(dev.od().value(0x1001, 0), Some(&Value::UInt(1)));
        assert_eq!(dev.od().value(0x6150, 2), Some(&Value::UInt(1)));
        // the faulty channel sends i32::MAX, the other its value
        let pdo = dev.sample(12, &[1.0, 2.0]).expect("operational");
        assert_eq!(pdo.payload(), &[10, 0, 0, 0, 0xFF, 0xFF, 0xFF, 0x7F]);
        let r = dev.set_fault(1, false, 20).expect("the error reset");
        assert_eq!(r.payload(), &[0, 0, 0, 0x02, 0, 0, 0, 0]);
        assert_eq!(dev.od().value(0x1001, 0), Some(&Value::UInt(0)));
        let pdo = dev.sample(21, &[1.0, 2.0]).expect("operational");
        assert_eq!(pdo.payload(), &[10, 0, 0, 0, 20, 0, 0, 0]);
    }

    #[test]
    fn configurations_that_cannot_be_emulated_are_refused() {
        let mut c = node5().config().clone();
        c.node = 0;
        assert_eq!(
            Transmitter::new(c.clone()).err().as_deref(),
            Some("node id 0: expected 1..=127")
        );
        c.node = 5;
        c.channels = vec![c.channels[0]; 3];
        assert_eq!(
            Transmitter::new(c.clone()).err().as_deref(),
            Some("node 5: 3 channels of INTEGER32 do not fit one 8-byte TPDO")
        );
        c.pv_object = 0x6100;
        assert!(
            Transmitter::new(c)
                .err()
                .is_some_and(|e| e.contains("0x6100 is not a CiA 404 process value"))
        );
    }
}

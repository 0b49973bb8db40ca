//! [`Counters`]: what a sink has seen, written as the `acquisition` metadata record.

use std::collections::{BTreeMap, BTreeSet};

use hydrobench_can::decode::SampleStatus;
use hydrobench_can::frame::{Frame, FrameKind};

/// What the sink has seen; written as the `acquisition` metadata record.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Counters {
    /// Frames per interface index.
    pub frames_per_iface: Vec<u64>,
    /// Frames per (interface, id | extended << 31; error frames: class bits | 1 << 30).
    pub frames_per_id: BTreeMap<(u16, u32), u64>,
    /// Kernel drops per interface index (sum of DROPCOUNT / SO_RXQ_OVFL deltas).
    pub kernel_drops: Vec<u64>,
    /// Error frames.
    pub error_frames: u64,
    /// Error frames that reported bus-off.
    pub bus_off: u64,
    /// Remote request frames.
    pub remote_frames: u64,
    /// Data frames whose id the DBC does not know (kept raw).
    pub unknown_id_frames: u64,
    /// The unknown ids (id | extended << 31).
    pub unknown_ids: BTreeSet<u32>,
    /// Decoded values per status, in [`SampleStatus::ALL`] order: valid, error, not
    /// available, out of range, unknown mux.
    pub values: [u64; 5],
    /// Input lines skipped as malformed (`--skip-bad`).
    pub bad_lines: u64,
    /// First and last frame timestamp \[ns\].
    pub span_ns: Option<(u64, u64)>,
}

/// Bit 30 of a counter key marks an error frame (its id holds error class bits).
const ERROR_KEY: u32 = 1 << 30;

/// The statuses in the order of [`Counters::values`].
const STATUSES: [SampleStatus; 5] = SampleStatus::ALL;

/// A counter key as candump writes the id (`ERR<class bits>` for error frames).
pub(super) fn id_text(key: u32) -> String {
    if key & ERROR_KEY != 0 {
        format!("ERR{:08X}", key & 0x1FFF_FFFF)
    } else if key & 1 << 31 != 0 {
        format!("{:08X}", key & 0x1FFF_FFFF)
    } else {
        format!("{key:03X}")
    }
}

impl Counters {
    /// Total frames.
    pub fn frames(&self) -> u64 {
        self.frames_per_iface.iter().sum()
    }

    /// A new interface.
    pub(super) fn add_interface(&mut self) {
        self.frames_per_iface.push(0);
        self.kernel_drops.push(0);
    }

    /// Counts `frame` (on a registered interface) by interface, id, kind and time; returns
    /// its key in [`Counters::frames_per_id`].
    pub(super) fn count_frame(&mut self, frame: &Frame) -> u32 {
        self.frames_per_iface[usize::from(frame.iface)] += 1;
        let key = if frame.kind == FrameKind::Error {
            frame.id | ERROR_KEY
        } else {
            frame.id | u32::from(frame.extended) << 31
        };
        *self.frames_per_id.entry((frame.iface, key)).or_insert(0) += 1;
        self.span_ns = Some(match self.span_ns {
            None => (frame.t_ns, frame.t_ns),
            Some((a, b)) => (a.min(frame.t_ns), b.max(frame.t_ns)),
        });
        match frame.kind {
            FrameKind::Error => {
                self.error_frames += 1;
                self.bus_off += u64::from(frame.is_bus_off());
            }
            FrameKind::Remote => self.remote_frames += 1,
            _ => {}
        }
        key
    }

    /// A data frame with the key `key` whose id the DBC does not know.
    pub(super) fn count_unknown(&mut self, key: u32) {
        self.unknown_id_frames += 1;
        self.unknown_ids.insert(key);
    }

    /// A decoded value.
    pub(super) fn count_value(&mut self, status: SampleStatus) {
        let i = match status {
            SampleStatus::Valid => 0,
            SampleStatus::Error => 1,
            SampleStatus::NotAvailable => 2,
            SampleStatus::OutOfRange => 3,
            SampleStatus::UnknownMux => 4,
        };
        self.values[i] += 1;
    }

    /// Adds the counts of `c` (another file of the same recording).
    pub(crate) fn add(&mut self, c: &Counters) {
        if self.frames_per_iface.len() < c.frames_per_iface.len() {
            self.frames_per_iface.resize(c.frames_per_iface.len(), 0);
            self.kernel_drops.resize(c.kernel_drops.len(), 0);
        }
        for (i, n) in c.frames_per_iface.iter().enumerate() {
            self.frames_per_iface[i] += n;
        }
        for (i, n) in c.kernel_drops.iter().enumerate() {
            self.kernel_drops[i] += n;
        }
        for (k, n) in &c.frames_per_id {
            *self.frames_per_id.entry(*k).or_insert(0) += n;
        }
        self.error_frames += c.error_frames;
        self.bus_off += c.bus_off;
        self.remote_frames += c.remote_frames;
        self.unknown_id_frames += c.unknown_id_frames;
        self.unknown_ids.extend(c.unknown_ids.iter().copied());
        for (v, n) in self.values.iter_mut().zip(c.values) {
            *v += n;
        }
        self.bad_lines += c.bad_lines;
        self.span_ns = match (self.span_ns, c.span_ns) {
            (Some((a, b)), Some((x, y))) => Some((a.min(x), b.max(y))),
            (a, b) => a.or(b),
        };
    }

    /// The counters as metadata: `frames`, `frames.<iface>`, `frames.<iface>.<id>` (id as
    /// candump writes it; error frames as `ERR<class bits>`), `kernel_drops[.<iface>]`, `error_frames`, `bus_off`,
    /// `remote_frames`, `unknown_id_frames`, `unknown_ids`, `values.<status>`,
    /// `bad_lines_skipped`, `first_frame_ns`, `last_frame_ns`.
    pub fn to_metadata(&self, interfaces: &[String]) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        let name = |i: usize| {
            interfaces
                .get(i)
                .cloned()
                .unwrap_or_else(|| format!("iface{i}"))
        };
        m.insert("frames".into(), self.frames().to_string());
        for (i, n) in self.frames_per_iface.iter().enumerate() {
            m.insert(format!("frames.{}", name(i)), n.to_string());
        }
        for (&(i, key), n) in &self.frames_per_id {
            m.insert(
                format!("frames.{}.{}", name(usize::from(i)), id_text(key)),
                n.to_string(),
            );
        }
        m.insert(
            "kernel_drops".into(),
            self.kernel_drops.iter().sum::<u64>().to_string(),
        );
        for (i, n) in self.kernel_drops.iter().enumerate() {
            m.insert(format!("kernel_drops.{}", name(i)), n.to_string());
        }
        m.insert("error_frames".into(), self.error_frames.to_string());
        m.insert("bus_off".into(), self.bus_off.to_string());
        m.insert("remote_frames".into(), self.remote_frames.to_string());
        m.insert(
            "unknown_id_frames".into(),
            self.unknown_id_frames.to_string(),
        );
        let ids: Vec<String> = self.unknown_ids.iter().map(|&k| id_text(k)).collect();
        m.insert("unknown_ids".into(), ids.join(","));
        for (s, n) in STATUSES.iter().zip(self.values) {
            m.insert(format!("values.{}", s.as_str()), n.to_string());
        }
        m.insert("bad_lines_skipped".into(), self.bad_lines.to_string());
        if let Some((a, b)) = self.span_ns {
            m.insert("first_frame_ns".into(), a.to_string());
            m.insert("last_frame_ns".into(), b.to_string());
        }
        m
    }
}

//! The multiplexing tree of a message, as cantools' DBC loader builds it: each signal's
//! multiplexor and the raw values that select it (`M`, `m<k>`, `m<k>M`, `SG_MUL_VAL_`),
//! each multiplexor's slot and the order in which a frame's multiplexors are decoded.

use std::collections::HashMap;

use can_dbc::{Dbc, MultiplexIndicator};

use super::types::{MAX_MULTIPLEXORS, Mux, SignalInfo};
use crate::{Error, Result};

/// Inclusive ranges -> sorted, merged.
pub(super) fn merged(mut r: Vec<(u64, u64)>) -> Vec<(u64, u64)> {
    r.sort_unstable();
    let mut out: Vec<(u64, u64)> = Vec::with_capacity(r.len());
    for (lo, hi) in r {
        match out.last_mut() {
            Some(last) if lo <= last.1.saturating_add(1) => last.1 = last.1.max(hi),
            _ => out.push((lo, hi)),
        }
    }
    out
}

pub(super) fn contains(ranges: &[(u64, u64)], v: u64) -> bool {
    ranges.iter().any(|&(lo, hi)| lo <= v && v <= hi)
}

/// Inclusive ranges of raw multiplexor values.
pub(super) type Ranges = Vec<(u64, u64)>;

/// A signal's place in its message's multiplexing: its multiplexor (index) and the values
/// that select it, or why it is never decoded.
pub(super) enum Plan {
    /// Decoded when its multiplexor (`None`: always) has one of these values.
    Decoded(Option<usize>, Ranges),
    /// Never decoded, as cantools never decodes it (its multiplexor is not marked `M`,
    /// is not in the message, or is skipped itself): the load warning's text.
    Skipped(String),
}

/// Each signal's multiplexor (index) and the values that select it, as cantools' DBC
/// loader assigns them.
pub(super) fn multiplexing(dbc: &Dbc, m: &can_dbc::Message) -> Result<Vec<Plan>> {
    let where_ = |s: &str| {
        format!(
            "signal {}.{s} (id 0x{:X})",
            m.name,
            m.id.raw() & 0x7FFF_FFFF
        )
    };
    let ends_m = |i: &MultiplexIndicator| {
        matches!(
            i,
            MultiplexIndicator::Multiplexor
                | MultiplexIndicator::MultiplexorAndMultiplexedSignal(_)
        )
    };
    let muxes: Vec<usize> = (0..m.signals.len())
        .filter(|&i| ends_m(&m.signals[i].multiplexer_indicator))
        .collect();
    let single = (muxes.len() == 1).then(|| muxes[0]);
    // SG_MUL_VAL_: signal -> (multiplexor name, ranges); a later line for a signal wins
    let mut extended: HashMap<&str, (&str, Ranges)> = HashMap::new();
    for e in dbc
        .extended_multiplex
        .iter()
        .filter(|e| e.message_id == m.id)
    {
        if !m.signals.iter().any(|s| s.name == e.signal_name) {
            return Err(Error::Dbc(format!(
                "SG_MUL_VAL_ {} {} {}: message {} has no signal {}",
                m.id.raw(),
                e.signal_name,
                e.multiplexor_signal_name,
                m.name,
                e.signal_name
            )));
        }
        let ranges: Vec<(u64, u64)> = e
            .mappings
            .iter()
            .map(|r| (r.min_value, r.max_value))
            .collect();
        if let Some((lo, hi)) = ranges.iter().find(|(lo, hi)| lo > hi) {
            return Err(Error::Dbc(format!(
                "SG_MUL_VAL_ {} {}: range {lo}-{hi} is empty",
                m.id.raw(),
                e.signal_name
            )));
        }
        extended.insert(&e.signal_name, (&e.multiplexor_signal_name, ranges));
    }
    let index_of = |name: &str| m.signals.iter().position(|s| s.name == name);
    let skipped = |s: &str, why: String| {
        Plan::Skipped(format!(
            "{}: {why}; the signal is never decoded (as cantools)",
            where_(s)
        ))
    };
    let mut out = Vec::with_capacity(m.signals.len());
    for (i, s) in m.signals.iter().enumerate() {
        let ext = extended.get(s.name.as_str());
        let ext_for = |mux: &str| {
            ext.filter(|(n, _)| *n == mux)
                .map(|(_, r)| r.clone())
                .unwrap_or_default()
        };
        let plan = match (s.multiplexer_indicator, single) {
            (MultiplexIndicator::Plain, _) => Plan::Decoded(None, Vec::new()),
            (_, Some(sm)) if sm == i => Plan::Decoded(None, Vec::new()),
            (indicator, Some(sm)) => {
                let mut ids = ext_for(&m.signals[sm].name);
                if let MultiplexIndicator::MultiplexedSignal(v) = indicator {
                    ids.push((v, v));
                }
                Plan::Decoded(Some(sm), merged(ids))
            }
            (_, None) => match ext {
                None => Plan::Decoded(None, Vec::new()),
                Some((mux, ranges)) => match index_of(mux) {
                    None => skipped(
                        &s.name,
                        format!(
                            "SG_MUL_VAL_ names multiplexor {mux}, which the message does not have"
                        ),
                    ),
                    Some(p) if !ends_m(&m.signals[p].multiplexer_indicator) => skipped(
                        &s.name,
                        format!("its multiplexor {mux} (SG_MUL_VAL_) is not marked M"),
                    ),
                    Some(p) => Plan::Decoded(Some(p), merged(ranges.clone())),
                },
            },
        };
        out.push(plan);
    }
    // what depends on a skipped multiplexor is never decoded either
    loop {
        let orphan = (0..out.len()).find_map(|i| match &out[i] {
            Plan::Decoded(Some(p), _) if matches!(out[*p], Plan::Skipped(_)) => Some((i, *p)),
            _ => None,
        });
        let Some((i, p)) = orphan else { break };
        out[i] = skipped(
            &m.signals[i].name,
            format!("its multiplexor {} is never decoded", m.signals[p].name),
        );
    }
    Ok(out)
}

/// Gives each multiplexor a slot and the union of its signals' values, and orders the
/// multiplexors parents first.
pub(super) fn mux_order(name: &str, id: u32, signals: &mut [SignalInfo]) -> Result<Vec<u16>> {
    let muxes: Vec<usize> = (0..signals.len())
        .filter(|&i| signals[i].mux == Mux::Multiplexor)
        .collect();
    if muxes.len() > MAX_MULTIPLEXORS {
        return Err(Error::Dbc(format!(
            "message {name} (0x{id:X}): {} multiplexors, at most {MAX_MULTIPLEXORS} are supported",
            muxes.len()
        )));
    }
    for (slot, &m) in muxes.iter().enumerate() {
        signals[m].slot = slot as u8;
        let mut defined = std::mem::take(&mut signals[m].defined);
        for s in signals.iter().filter(|s| s.mux_parent == Some(m as u16)) {
            defined.extend_from_slice(&s.mux_values);
        }
        signals[m].defined = merged(defined);
    }
    let depth = |mut i: usize| -> Option<usize> {
        let mut d = 0;
        while let Some(p) = signals[i].mux_parent {
            d += 1;
            if d > signals.len() {
                return None;
            }
            i = usize::from(p);
        }
        Some(d)
    };
    let mut order = Vec::with_capacity(muxes.len());
    for &m in &muxes {
        let d = depth(m).ok_or_else(|| {
            Error::Dbc(format!(
                "message {name} (0x{id:X}): multiplexor {} depends on itself (SG_MUL_VAL_ cycle)",
                signals[m].name
            ))
        })?;
        order.push((d, m as u16));
    }
    order.sort_unstable();
    Ok(order.into_iter().map(|(_, m)| m).collect())
}

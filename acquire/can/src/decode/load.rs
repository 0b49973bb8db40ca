//! Loading a DBC: parsing it (the `can-dbc` crate), checking what the parser does not,
//! and turning each signal into an extraction plan; every role of stand.toml is checked
//! against it.

use std::collections::HashMap;

use can_dbc::{
    AttributeValue, ByteOrder, Dbc, MessageId, MultiplexIndicator, NumericValue,
    SignalExtendedValueType, ValueDescription, ValueType,
};

use crate::stand::StandConfig;
use crate::{Error, Result};

use super::j1939::{ANY_SOURCE, is_j1939, key, pgn};
use super::mux::{Plan, multiplexing, mux_order};
use super::text::{INDEPENDENT_SIGNALS, check_ids};
use super::types::*;

fn numeric(v: &NumericValue) -> f64 {
    match *v {
        NumericValue::Uint(u) => u as f64,
        NumericValue::Int(i) => i as f64,
        NumericValue::Double(d) => d,
    }
}

fn string_attribute(value: Option<&AttributeValue>) -> Option<String> {
    match value {
        Some(AttributeValue::String(s)) if !s.is_empty() => Some(s.clone()),
        _ => None,
    }
}

/// What an error about a stand.toml name adds when the name is a `BO_`/`SG_` name whose
/// long name (`long`) the DBC uses instead.
fn long_name_hint(long: Option<&str>) -> String {
    long.map(|l| {
        format!(" (that is the DBC's short name; stand.toml names it by its long name \"{l}\")")
    })
    .unwrap_or_default()
}

impl Decoder {
    /// Parses `dbc_text` and checks every role of `stand` against it (message and
    /// signal exist, the declared unit matches the DBC's).
    pub fn new(dbc_text: &str, stand: &StandConfig) -> Result<Decoder> {
        check_ids(dbc_text)?;
        let dbc = Dbc::try_from(dbc_text)?;
        let mut messages = Vec::new();
        let mut by_key = HashMap::new();
        let mut by_pgn = HashMap::new();
        let mut warnings = Vec::new();
        for m in dbc
            .messages
            .iter()
            .filter(|m| m.name != INDEPENDENT_SIGNALS)
        {
            let (id, extended) = match m.id {
                MessageId::Standard(id) => (u32::from(id), false),
                MessageId::Extended(id) => (id, true),
            };
            let name = string_attribute(dbc.message_attribute(m.id, "SystemMessageLongSymbol"))
                .unwrap_or_else(|| m.name.clone());
            let len = u8::try_from(m.size)
                .ok()
                .filter(|l| *l <= 64)
                .ok_or_else(|| {
                    Error::Dbc(format!("message {name} (0x{id:X}): length {} > 64", m.size))
                })?;
            let plans = multiplexing(&dbc, m)?;
            let choices = |signal: &str| -> Vec<(u64, u64)> {
                dbc.value_descriptions
                    .iter()
                    .filter_map(|v| match v {
                        ValueDescription::Signal {
                            message_id,
                            name,
                            value_descriptions,
                        } if *message_id == m.id && name == signal => Some(value_descriptions),
                        _ => None,
                    })
                    .flatten()
                    .filter_map(|d| u64::try_from(d.id).ok().map(|v| (v, v)))
                    .collect()
            };
            // index of each DBC signal among the decoded ones (a skipped signal has none)
            let mut next = 0;
            let kept: Vec<Option<usize>> = plans
                .iter()
                .map(|plan| match plan {
                    Plan::Decoded(..) => {
                        next += 1;
                        Some(next - 1)
                    }
                    Plan::Skipped(_) => None,
                })
                .collect();
            let mut signals = Vec::with_capacity(m.signals.len());
            for (s, plan) in m.signals.iter().zip(&plans) {
                let (parent, values) = match plan {
                    Plan::Decoded(parent, values) => (parent.and_then(|p| kept[p]), values),
                    Plan::Skipped(why) => {
                        warnings.push(why.clone());
                        continue;
                    }
                };
                let where_ = || format!("signal {name}.{} (id 0x{id:X})", s.name);
                if s.size == 0 || s.size > 64 {
                    return Err(Error::Dbc(format!(
                        "{}: size {} bits, expected 1..=64",
                        where_(),
                        s.size
                    )));
                }
                if s.start_bit >= 512 {
                    return Err(Error::Dbc(format!(
                        "{}: start bit {} beyond 64 bytes",
                        where_(),
                        s.start_bit
                    )));
                }
                let signed = s.value_type == ValueType::Signed;
                let encoding = match dbc.extended_value_type_for_signal(m.id, &s.name) {
                    None | Some(SignalExtendedValueType::SignedOrUnsignedInteger) => {
                        Encoding::Integer
                    }
                    Some(SignalExtendedValueType::IEEEfloat32Bit) if s.size == 32 => {
                        Encoding::Float32
                    }
                    Some(SignalExtendedValueType::IEEEdouble64bit) if s.size == 64 => {
                        Encoding::Float64
                    }
                    Some(t) => {
                        return Err(Error::Dbc(format!(
                            "{}: SIG_VALTYPE_ {t:?} on a {}-bit signal (a float has 32 bits, a double 64)",
                            where_(),
                            s.size
                        )));
                    }
                };
                let is_mux = matches!(
                    s.multiplexer_indicator,
                    MultiplexIndicator::Multiplexor
                        | MultiplexIndicator::MultiplexorAndMultiplexedSignal(_)
                );
                let mux = if is_mux {
                    Mux::Multiplexor
                } else if parent.is_some() {
                    Mux::Multiplexed(values.first().map_or(0, |r| r.0))
                } else {
                    Mux::Plain
                };
                let (lo, hi) = (numeric(&s.min), numeric(&s.max));
                signals.push(SignalInfo {
                    name: string_attribute(dbc.signal_attribute(
                        m.id,
                        &s.name,
                        "SystemSignalLongSymbol",
                    ))
                    .unwrap_or_else(|| s.name.clone()),
                    short_name: s.name.clone(),
                    unit: s.unit.clone(),
                    role: None,
                    start_bit: s.start_bit as u16,
                    size: s.size as u16,
                    big_endian: s.byte_order == ByteOrder::BigEndian,
                    signed,
                    encoding,
                    factor: s.factor,
                    offset: s.offset,
                    mux,
                    mux_parent: parent.map(|p| p as u16),
                    mux_values: values.clone(),
                    to_column: 1.0,
                    conversion: None,
                    valid: (lo < hi).then_some((lo, hi)),
                    defined: if is_mux { choices(&s.name) } else { Vec::new() },
                    slot: 0,
                });
            }
            let mux_order = mux_order(&name, id, &mut signals)?;
            let index = u16::try_from(messages.len())
                .map_err(|_| Error::Dbc("more than 65535 messages".into()))?;
            let j1939 = is_j1939(&dbc, m.id) || stand.j1939.contains(&name);
            let previous = if j1939 && extended {
                let pgn = pgn(id);
                by_pgn.entry(ANY_SOURCE | pgn).or_insert(index);
                by_pgn.insert(pgn << 8 | id & 0xFF, index)
            } else {
                by_key.insert(key(id, extended), index)
            };
            if previous.is_some() {
                return Err(Error::Dbc(format!(
                    "message {name}: id 0x{id:X} defined twice{}",
                    if j1939 && extended {
                        " (as a J1939 PGN and source address)"
                    } else {
                        ""
                    }
                )));
            }
            let cycle_ms = match dbc.resolved_message_attribute(m.id, "GenMsgCycleTime") {
                None => None,
                Some(AttributeValue::Uint(v)) => u32::try_from(*v).ok(),
                Some(AttributeValue::Int(v)) => u32::try_from(*v).ok(),
                Some(AttributeValue::Double(v)) if v.is_finite() && *v >= 0.0 => {
                    Some(v.round() as u32)
                }
                Some(other) => {
                    return Err(Error::Dbc(format!(
                        "message {name} (0x{id:X}): GenMsgCycleTime {other:?}, expected a number of ms"
                    )));
                }
            }
            .filter(|ms| *ms > 0);
            messages.push(MessageInfo {
                name,
                short_name: m.name.clone(),
                id,
                extended,
                len,
                signals,
                cycle_ms,
                j1939,
                markers: j1939 || stand.markers_everywhere,
                mux_order,
            });
        }
        for n in &stand.j1939 {
            if !messages.iter().any(|m| m.name == *n) {
                return Err(Error::Stand(format!(
                    "[j1939] messages: \"{n}\" is not in the DBC"
                )));
            }
        }
        for map in &stand.roles {
            let role_key = map.role.key();
            let message_hint = long_name_hint(
                messages
                    .iter()
                    .find(|m| m.short_name == map.message && m.name != map.message)
                    .map(|m| m.name.as_str()),
            );
            // A CANopen role's signal sits in whichever TPDO maps it.
            let msg = messages
                .iter_mut()
                .find(|m| {
                    if map.message.is_empty() {
                        m.signals.iter().any(|s| s.name == map.signal)
                    } else {
                        m.name == map.message
                    }
                })
                .ok_or_else(|| {
                    if let Some((node, index, sub)) = map.canopen {
                        return Error::Stand(format!(
                            "[roles.{role_key}] node {node} object 0x{index:04X}:{sub:02X}: no TPDO of the node maps it (the recorder reads the mappings from the nodes on a live bus; without one, as in import, they come from the node's EDS: eds = \"...\" under its [[canopen.nodes]])"
                        ));
                    }
                    Error::Stand(format!(
                        "[roles.{role_key}] message \"{}\" is not in the DBC{message_hint}",
                        map.message
                    ))
                })?;
            let msg_name = msg.name.clone();
            let signal_hint = long_name_hint(
                msg.signals
                    .iter()
                    .find(|s| s.short_name == map.signal && s.name != map.signal)
                    .map(|s| s.name.as_str()),
            );
            let sig = msg
                .signals
                .iter_mut()
                .find(|s| s.name == map.signal)
                .ok_or_else(|| {
                    Error::Stand(format!(
                        "[roles.{role_key}] signal \"{}\" is not in DBC message {msg_name}{signal_hint}",
                        map.signal
                    ))
                })?;
            if sig.unit != map.unit
                && let Some((node, index, sub)) = map.canopen
            {
                return Err(Error::Stand(format!(
                    "[roles.{role_key}] unit: stand.toml says \"{}\", node {node} reports \"{}\" for 0x{index:04X}:{sub:02X} (its object 0x6131:{sub:02X})",
                    map.unit, sig.unit
                )));
            }
            if sig.unit != map.unit {
                return Err(Error::Stand(format!(
                    "[roles.{role_key}] unit: stand.toml says \"{}\", the DBC signal {msg_name}.{} says \"{}\"",
                    map.unit, sig.name, sig.unit
                )));
            }
            if let Some(r) = sig.role {
                return Err(Error::Stand(format!(
                    "[roles.{role_key}] signal {msg_name}.{} already feeds {}",
                    sig.name,
                    r.key()
                )));
            }
            sig.role = Some(map.role);
            sig.to_column = map.to_column;
            sig.conversion = stand
                .calibration
                .iter()
                .find(|c| c.role == map.role)
                .map(|c| c.conversion.clone());
            sig.unit = map.role.column_unit().to_owned();
            sig.valid = Some(map.valid);
        }
        let mut by_std_id = vec![u16::MAX; 0x800];
        for (&k, &index) in &by_key {
            if let Some(slot) = by_std_id.get_mut(k as usize) {
                *slot = index;
            }
        }
        Ok(Decoder {
            messages,
            by_key,
            by_std_id,
            by_pgn,
            stand: stand.clone(),
            warnings,
        })
    }
}

//! A trigger with its windows, and where its spans go (see the [`super`] docs).

use std::collections::BTreeMap;

use super::expr;
use crate::{Error, Result};
use hydrobench_can::stand::StandConfig;

/// The longest `--pre` the ring buffer keeps \[s\].
pub const MAX_PRE_S: f64 = 60.0;

/// The longest `--post` \[s\] (a span is written once its post window has passed).
pub const MAX_POST_S: f64 = 3600.0;

/// What fires.
#[derive(Debug, Clone, PartialEq)]
pub enum Trigger {
    /// A condition on role values.
    Condition(expr::Condition),
    /// Each cycle of the analysis.
    Cycle,
}

/// Where the spans go.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Each span its own file, `stem-001.mcap`, `stem-002.mcap`, ... beside `--out`.
    Files,
    /// One file `--out`, the spans marked on `/events`.
    Marks,
}

/// What happens to the frames outside every span.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outside {
    /// Not written.
    Discard,
    /// Written: the whole stream goes into `--out`.
    Keep,
}

impl Outside {
    /// `discarded` or `kept`, as the metadata says it.
    pub fn as_str(self) -> &'static str {
        match self {
            Outside::Discard => "discarded",
            Outside::Keep => "kept",
        }
    }
}

/// A trigger with its windows.
#[derive(Debug, Clone, PartialEq)]
pub struct TriggerSpec {
    /// What fires.
    pub trigger: Trigger,
    /// The text given.
    pub text: String,
    /// Time kept before a firing \[ns\].
    pub pre_ns: u64,
    /// Time written after a firing \[ns\].
    pub post_ns: u64,
}

/// Parses a duration: `5s`, `500ms`, `2m`, or seconds without a unit.
pub fn parse_duration_ns(flag: &str, text: &str) -> Result<u64> {
    let t = text.trim();
    let (num, unit_s) = if let Some(n) = t.strip_suffix("ms") {
        (n, 1e-3)
    } else if let Some(n) = t.strip_suffix('s') {
        (n, 1.0)
    } else if let Some(n) = t.strip_suffix("min") {
        (n, 60.0)
    } else if let Some(n) = t.strip_suffix('m') {
        (n, 60.0)
    } else {
        (t, 1.0)
    };
    let v: f64 = num.trim().parse().map_err(|_| {
        Error::Trigger(format!(
            "{flag} {text:?}: expected a duration, e.g. 5s, 500ms or 2m"
        ))
    })?;
    if !(v.is_finite() && v >= 0.0) {
        return Err(Error::Trigger(format!(
            "{flag} {text:?}: expected a duration >= 0"
        )));
    }
    Ok((v * unit_s * 1e9).round() as u64)
}

impl TriggerSpec {
    /// Parses `--trigger TEXT --pre PRE --post POST` for `stand`.
    pub fn parse(text: &str, pre: &str, post: &str, stand: &StandConfig) -> Result<TriggerSpec> {
        let pre_ns = parse_duration_ns("--pre", pre)?;
        let post_ns = parse_duration_ns("--post", post)?;
        if pre_ns as f64 > MAX_PRE_S * 1e9 {
            return Err(Error::Trigger(format!(
                "--pre {pre}: the ring buffer keeps at most {MAX_PRE_S} s before a trigger"
            )));
        }
        if post_ns as f64 > MAX_POST_S * 1e9 {
            return Err(Error::Trigger(format!(
                "--post {post}: at most {MAX_POST_S} s after a trigger"
            )));
        }
        let trigger = if text.trim() == "cycle" {
            let mapped = |r| stand.roles.iter().any(|m| m.role == r);
            use hydrobench_can::stand::Role;
            for r in [Role::PPiston, Role::Phi] {
                if !mapped(r) {
                    return Err(Error::Trigger(format!(
                        "cycle: the cycles are segmented on {} and {}; stand.toml maps no {}",
                        Role::PPiston.key(),
                        Role::Phi.key(),
                        r.key()
                    )));
                }
            }
            Trigger::Cycle
        } else {
            Trigger::Condition(expr::Condition::parse(text, stand)?)
        };
        Ok(TriggerSpec {
            trigger,
            text: text.trim().to_owned(),
            pre_ns,
            post_ns,
        })
    }

    /// The `trigger.*` keys of the `run` metadata.
    pub fn metadata(&self, mode: Mode, outside: Outside) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        let condition = match &self.trigger {
            Trigger::Condition(c) => c.to_string(),
            Trigger::Cycle => "cycle".to_owned(),
        };
        m.insert("trigger.condition".into(), condition);
        m.insert(
            "trigger.pre_s".into(),
            (self.pre_ns as f64 / 1e9).to_string(),
        );
        m.insert(
            "trigger.post_s".into(),
            (self.post_ns as f64 / 1e9).to_string(),
        );
        m.insert(
            "trigger.mode".into(),
            match mode {
                Mode::Files => "files",
                Mode::Marks => "marks",
            }
            .into(),
        );
        m.insert("trigger.outside".into(), outside.as_str().into());
        m
    }
}

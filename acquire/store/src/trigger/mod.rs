//! Triggered recording: only the spans around something that happened are written, each
//! as its own file or as `/events` markers in one file.
//!
//! A trigger is a condition on decoded role values or `cycle`:
//!
//! ```text
//! trigger   := "cycle" | condition
//! condition := term ("or" term)*          ("and" binds first)
//! term      := atom ("and" atom)*
//! atom      := ["rising" | "falling"] ROLE (">" | ">=" | "<" | "<=") NUMBER UNIT
//! ```
//!
//! ROLE is a role stand.toml maps (`p_piston`, `phi`, ...); UNIT one that converts to the
//! role's unit ([`hydrobench_can::stand::Role::factor_from`]: `MPa`, `bar`, `kPa`, `Pa`
//! for pressures, `rad`, `deg` for the angle, `%`, `degC`). A level atom fires at every
//! sample where it holds, an edge at the sample where it starts (`rising`) or stops
//! (`falling`) holding; the first sample of a role is no edge. `cycle` fires once per
//! lift-hold-lower cycle, segmented as `hydrobench analyse` segments it, found by the
//! streaming cycle watch `hydrobench_cycles::stream` (one cycle is final 3.1 s after its
//! lift, with the defaults; the live cycles of the recorder use the same watch).
//!
//! **Spans.** A firing at time t asks for [t - pre, t + post]; a cycle for [its start - pre,
//! its end + post]. Spans that overlap or touch are one span (a trigger in the post window
//! extends it). A ring buffer ([`TriggerSink`]) holds the frames that may still fall in a
//! span, at most [`MAX_PRE_S`] of `--pre` (plus, for `cycle`, the cycle in progress: the
//! watch's window, at most `hydrobench_cycles::stream::MAX_WINDOW_S`).
//!
//! **Frames outside every span** are never lost without the user's word: with
//! [`Outside::Discard`] they are not written (their count goes into each file's `trigger`
//! record), with [`Outside::Keep`] the whole stream is written to one file as well. Every
//! file's `run` metadata says which (`trigger.outside`).
//!
//! ```
//! use hydrobench_can::stand::StandConfig;
//! use hydrobench_store::trigger::{Trigger, TriggerSpec};
//!
//! let stand = StandConfig::from_toml_str(hydrobench_can::STAND_TOML)?;
//! let spec = TriggerSpec::parse("rising p_piston > 150bar", "5s", "10s", &stand)?;
//! assert_eq!(spec.pre_ns, 5_000_000_000);
//! let Trigger::Condition(c) = &spec.trigger else { unreachable!() };
//! assert_eq!(c.atoms()[0].threshold, 15.0); // MPa, the role's unit
//! # Ok::<(), hydrobench_store::Error>(())
//! ```

pub mod expr;
mod sink;
mod spec;

pub use self::expr::GRAMMAR;
pub use self::sink::{SpanFiles, TriggerSink};
pub use self::spec::{
    MAX_POST_S, MAX_PRE_S, Mode, Outside, Trigger, TriggerSpec, parse_duration_ns,
};

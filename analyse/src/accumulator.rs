//! Was the accumulator connected during a recorded run? One answer for `hydrobench fit`,
//! `check` and `report`, so that they cannot disagree on a file.
//!
//! [`decide`] takes, in this order: the command line's `--accumulator`, then the run
//! metadata's `accumulator` (`on` / `off`), then the data ([`from_pressure`]: the
//! accumulator pressure moves when the accumulator is connected). The first source that
//! says something decides; the others are still looked at, and when one says otherwise
//! (or the metadata value is neither `on` nor `off`) [`Decision::warning`] says so, in the
//! one wording every command prints.
//!
//! ```
//! use std::collections::BTreeMap;
//! use hydrobench_analyse::accumulator::{decide, Source};
//! use hydrobench_model::bench::{key, Accumulator};
//! use hydrobench_model::trace::{Trace, P_ACCUMULATOR_MPA};
//!
//! // P_A swings 10 -> 12 MPa: the data says connected; the metadata says off and wins.
//! let mut trace = Trace::new(vec![0.0, 1.0, 2.0]);
//! trace.set_column(P_ACCUMULATOR_MPA, vec![10.0, 12.0, 10.5]);
//! let meta = BTreeMap::from([(key::ACCUMULATOR.to_owned(), "off".to_owned())]);
//! let d = decide(None, &meta, &trace)?;
//! assert_eq!((d.accumulator, d.source), (Accumulator::Off, Source::Metadata));
//! assert_eq!(
//!     d.warning.as_deref(),
//!     Some("accumulator off from the run metadata, but the accumulator pressure says \
//!           connected (P_A spans 2.00 MPa)")
//! );
//! # Ok::<(), hydrobench_analyse::Error>(())
//! ```

use std::collections::BTreeMap;

use hydrobench_model::bench::Accumulator;
use hydrobench_model::trace::{P_ACCUMULATOR_MPA, Trace};
use serde::Serialize;

use crate::{Error, Result};

/// A span of P_A above this means the accumulator was connected \[MPa\]: 25 x the stand's
/// 0.02 MPa sensor noise. With the accumulator the recuperation cylinder charges it while
/// lowering and the lift discharges it (MPa of swing); without it the disconnected
/// accumulator holds its pressure.
pub const CONNECTED_SPAN_MPA: f64 = 0.5;

/// What the data says: the accumulator setting and the evidence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PressureEvidence {
    /// Connected when the span exceeds [`CONNECTED_SPAN_MPA`].
    pub accumulator: Accumulator,
    /// max - min of the finite P_A samples \[MPa\].
    pub span_mpa: f64,
}

/// The accumulator setting a recording's own data shows (see [`CONNECTED_SPAN_MPA`]);
/// `None` without a `p_accumulator_mpa` column or without a finite value in it.
pub fn from_pressure(trace: &Trace) -> Option<PressureEvidence> {
    let pa = trace.column(P_ACCUMULATOR_MPA)?;
    let (lo, hi) = pa
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    (hi >= lo).then(|| PressureEvidence {
        accumulator: Accumulator::from_connected(hi - lo > CONNECTED_SPAN_MPA),
        span_mpa: hi - lo,
    })
}

/// Where a [`Decision`] came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The command line's `--accumulator`.
    Flag,
    /// The run metadata's `accumulator`.
    Metadata,
    /// The accumulator pressure ([`from_pressure`]).
    Pressure,
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Source::Flag => "--accumulator",
            Source::Metadata => "the run metadata",
            Source::Pressure => "the accumulator pressure",
        })
    }
}

/// Whether the accumulator was connected, where that came from, and what disagreed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Decision {
    /// The setting used.
    pub accumulator: Accumulator,
    /// The source that decided.
    pub source: Source,
    /// For the user, when a source disagrees, the metadata value is unusable, or the
    /// metadata is silent and the data decided (the same text from every command; the
    /// caller prefixes the file).
    pub warning: Option<String>,
}

fn says(e: &PressureEvidence) -> String {
    let state = if e.accumulator.is_connected() {
        "connected"
    } else {
        "not connected"
    };
    format!("{state} (P_A spans {:.2} MPa)", e.span_mpa)
}

/// The accumulator setting of a recorded run: `flag` (the command line), else the
/// `metadata`'s `accumulator`, else the `trace`'s accumulator pressure (see the module docs).
///
/// Errors: without a flag, a metadata value other than `on` / `off`; no source at all (no
/// flag, no metadata, no accumulator pressure).
pub fn decide(
    flag: Option<Accumulator>,
    metadata: &BTreeMap<String, String>,
    trace: &Trace,
) -> Result<Decision> {
    let meta = match (flag, Accumulator::from_metadata(metadata)) {
        (None, Err(e)) => return Err(Error::RunMeta(e)),
        (_, m) => m,
    };
    let data = from_pressure(trace);
    let (accumulator, source) = match (flag, &meta, data) {
        (Some(a), _, _) => (a, Source::Flag),
        (None, Ok(Some(a)), _) => (*a, Source::Metadata),
        (None, _, Some(e)) => (e.accumulator, Source::Pressure),
        (None, _, None) => return Err(Error::AccumulatorUnknown),
    };
    let mut against = Vec::new();
    if source == Source::Flag {
        match &meta {
            Ok(Some(m)) if *m != accumulator => against.push(format!("the run metadata says {m}")),
            Err(e) => against.push(format!("{e} (ignored)")),
            _ => {}
        }
    }
    if let Some(e) = data.filter(|e| source != Source::Pressure && e.accumulator != accumulator) {
        against.push(format!("the accumulator pressure says {}", says(&e)));
    }
    let warning = match (source, data) {
        (Source::Pressure, Some(e)) => Some(format!(
            "accumulator {accumulator} from the accumulator pressure (P_A spans {:.2} MPa); \
             the run metadata does not say",
            e.span_mpa
        )),
        _ if against.is_empty() => None,
        _ => Some(format!(
            "accumulator {accumulator} from {source}, but {}",
            against.join(" and ")
        )),
    };
    Ok(Decision {
        accumulator,
        source,
        warning,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use hydrobench_model::bench::key;

    fn trace(pa: Option<&[f64]>) -> Trace {
        let mut t = Trace::new(vec![0.0, 1.0, 2.0]);
        if let Some(pa) = pa {
            t.set_column(P_ACCUMULATOR_MPA, pa.to_vec());
        }
        t
    }

    fn meta(v: Option<&str>) -> BTreeMap<String, String> {
        v.map(|v| (key::ACCUMULATOR.to_owned(), v.to_owned()))
            .into_iter()
            .collect()
    }

    const SWINGS: &[f64] = &[10.0, 12.0, 10.5];
    const HOLDS: &[f64] = &[8.0, 8.02, f64::NAN];

    /// Asserts the decision of (flag, metadata, P_A) and a part of its warning.
    fn expect(
        flag: Option<Accumulator>,
        m: Option<&str>,
        pa: Option<&[f64]>,
        want: (Accumulator, Source),
        warning: Option<&str>,
    ) -> Result<()> {
        let d = decide(flag, &meta(m), &trace(pa))?;
        let case = format!("{flag:?} {m:?} {pa:?}: {d:?}");
        assert_eq!((d.accumulator, d.source), want, "{case}");
        match (warning, &d.warning) {
            (None, None) => {}
            (Some(w), Some(found)) => assert!(found.contains(w), "{case}"),
            _ => panic!("warning: {case}"),
        }
        Ok(())
    }

    #[test]
    fn the_flag_then_the_metadata_then_the_data_decide() -> Result<()> {
        use Accumulator::{Off, On};
        use Source::{Flag, Metadata, Pressure};
        expect(Some(Off), Some("off"), Some(HOLDS), (Off, Flag), None)?;
        expect(
            Some(On),
            Some("off"),
            Some(SWINGS),
            (On, Flag),
            Some("accumulator on from --accumulator, but the run metadata says off"),
        )?;
        expect(
            Some(On),
            Some("off"),
            Some(HOLDS),
            (On, Flag),
            Some(
                "but the run metadata says off and the accumulator pressure says not \
                 connected (P_A spans 0.02 MPa)",
            ),
        )?;
        expect(
            Some(Off),
            Some("yes"),
            None,
            (Off, Flag),
            Some("but run metadata accumulator = \"yes\", expected on or off (ignored)"),
        )?;
        expect(None, Some("on"), Some(SWINGS), (On, Metadata), None)?;
        expect(None, Some("on"), None, (On, Metadata), None)?;
        expect(
            None,
            Some("on"),
            Some(HOLDS),
            (On, Metadata),
            Some(
                "accumulator on from the run metadata, but the accumulator pressure says not connected",
            ),
        )?;
        expect(
            None,
            None,
            Some(SWINGS),
            (On, Pressure),
            Some(
                "accumulator on from the accumulator pressure (P_A spans 2.00 MPa); the run \
                 metadata does not say",
            ),
        )?;
        expect(
            None,
            None,
            Some(HOLDS),
            (Off, Pressure),
            Some("P_A spans 0.02 MPa"),
        )
    }

    #[test]
    fn nothing_to_go_by_and_a_bad_value_without_a_flag_are_errors() {
        let none = decide(None, &meta(None), &trace(None)).expect_err("no source");
        assert!(
            none.to_string()
                .contains("does not say whether the accumulator was connected"),
            "{none}"
        );
        let bad = decide(None, &meta(Some("yes")), &trace(Some(SWINGS))).expect_err("bad value");
        assert_eq!(
            bad.to_string(),
            "run metadata accumulator = \"yes\", expected on or off"
        );
    }
}

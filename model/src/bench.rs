//! The vocabulary of a bench run, shared by every crate: the run-metadata keys, the typed
//! run metadata, the accumulator setting, a series of runs and the seal-wear limit.
//!
//! A recording's `run` metadata is a string map (MCAP metadata). The keys are named once
//! here ([`key`]); [`RunMeta::parse`] reads the ones the code interprets into types, with
//! errors that name the key, the value and what was expected, and keeps the rest as text.
//!
//! ```
//! use std::collections::BTreeMap;
//! use hydrobench_model::bench::{key, Accumulator, RunMeta, Series};
//!
//! let mut map = BTreeMap::new();
//! map.insert(key::ACCUMULATOR.to_owned(), "on".to_owned());
//! map.insert(key::LOAD_KG.to_owned(), "572.5".to_owned());
//! map.insert(key::STAND.to_owned(), "LV-184A-10".to_owned());
//! let meta = RunMeta::parse(&map)?;
//! assert_eq!(meta.accumulator, Some(Accumulator::On));
//! assert_eq!(meta.load_kg, Some(572.5));
//! assert_eq!(meta.extra[key::STAND], "LV-184A-10");
//! assert_eq!(meta.to_map(), map);
//!
//! let series = Series::of(&map, &[key::ACCUMULATOR.to_owned()]);
//! assert_eq!(series.to_string(), "accumulator=on");
//! assert_eq!(series.accumulator(), Some(Accumulator::On));
//! # Ok::<(), hydrobench_model::Error>(())
//! ```

use std::collections::BTreeMap;
use std::fmt;

use serde::{Serialize, Serializer};

use crate::{Error, Result};

/// The paper's seal-wear limit: a logarithmic decrement of the pressure oscillation after a
/// stop at or below this value means worn seals (introduction, ref. \[1\]).
pub const SEAL_WEAR_LOG_DECREMENT: f64 = 0.533;

/// Significant digits of a long decimal in run metadata as people read it (the report, the
/// live page): `noise.phi` 0.0008726646259971648 rad reads 0.0008727; the file keeps the
/// exact text.
pub const METADATA_DIGITS: i32 = 4;

/// `v` with `digits` significant digits (at least the integer digits) and a decimal point;
/// never `-0`. The one rounding rule for numbers people read: `hydrobench-reports` sets
/// the language's separator on it, the recorder's live page uses it as it is (the
/// recorder does not depend on the reports crate, which pulls plotters).
pub fn significant(v: f64, digits: i32) -> String {
    if !v.is_finite() {
        return v.to_string();
    }
    let decimals = if v == 0.0 {
        (digits - 1).max(0)
    } else {
        (digits - 1 - v.abs().log10().floor() as i32).clamp(0, 12)
    } as usize;
    let s = format!("{v:.decimals$}");
    if s == format!("-{:.decimals$}", 0.0) {
        format!("{:.decimals$}", 0.0)
    } else {
        s
    }
}

/// The value of a run-metadata text that people read rounded ([`METADATA_DIGITS`]): a
/// decimal with a point longer than 8 characters (a noise level computed in radians, say);
/// `None` for anything else (ids, counts, `0.02`, `on`), which is shown as it is.
pub fn long_decimal(value: &str) -> Option<f64> {
    value
        .parse::<f64>()
        .ok()
        .filter(|x| x.is_finite() && value.contains('.') && value.len() > 8)
}

/// A run-metadata value as people read it, with a decimal point: a [`long_decimal`] to
/// [`METADATA_DIGITS`] significant digits, anything else unchanged.
pub fn metadata_for_people(value: &str) -> String {
    long_decimal(value).map_or_else(|| value.to_owned(), |x| significant(x, METADATA_DIGITS))
}

/// Logarithmic decrement of the oscillation of `p` after a stop (the measure the seal-wear
/// limit [`SEAL_WEAR_LOG_DECREMENT`] applies to; `analyse::cycles` calls it per cycle, the
/// stand twin's tests and calibration too):
/// delta = ln(H_1 / H_m) / (m - 1) over the successive peak-to-peak swings H_k (a maximum
/// minus the next minimum), starting at the largest swing. Peak-to-peak swings make it
/// independent of the settled level; for a damped oscillation they shrink by exp(delta) per
/// period, as the amplitudes do.
///
/// The turning points have a hysteresis of 2 x `min_amplitude`: a maximum counts once `p`
/// has fallen that far below it, a minimum once `p` has risen that far above it. Sensor
/// noise (0.02 MPa on the bench, the default threshold 0.1 MPa) then makes no turning
/// points: taking every local extremum of 1 kHz samples, as this did, let noise end the
/// swing run early or make swings of a stop that does not ring at all. NaN samples are
/// skipped; the level before the first turn (the lift's end) is no maximum.
pub fn log_decrement(p: &[f64], min_amplitude: f64) -> Option<f64> {
    ringing(p, min_amplitude).map(|r| r.log_decrement)
}

/// The ringing of `p` after a stop: [`log_decrement`] with the swings it used and their
/// period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ringing {
    /// delta = ln(H_1 / H_m) / (m - 1) ([`log_decrement`]).
    pub log_decrement: f64,
    /// Number of swings m it spans.
    pub swings: usize,
    /// Mean distance between the maxima of those swings, in samples (multiply by the
    /// sample interval for the oscillation period).
    pub period_samples: f64,
}

/// [`log_decrement`] with the swings and the period of the maxima it used.
pub fn ringing(p: &[f64], min_amplitude: f64) -> Option<Ringing> {
    let h = 2.0 * min_amplitude;
    // (swing, index of its maximum)
    let mut swings: Vec<(f64, usize)> = Vec::new();
    let (mut hi, mut lo) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut i_hi = 0usize;
    let mut last_max: Option<(f64, usize)> = None;
    // None before the first turn, then whether p is rising (tracking `hi`) or falling (`lo`)
    let mut rising: Option<bool> = None;
    for (i, &x) in p.iter().enumerate().filter(|(_, x)| !x.is_nan()) {
        if x > hi {
            (hi, i_hi) = (x, i);
        }
        lo = lo.min(x);
        match rising {
            None if x > lo + h => (rising, hi, i_hi) = (Some(true), x, i),
            None if x < hi - h => (rising, lo) = (Some(false), x),
            Some(true) if x < hi - h => {
                last_max = Some((hi, i_hi));
                (rising, lo) = (Some(false), x);
            }
            Some(false) if x > lo + h => {
                if let Some((m, at)) = last_max.take() {
                    swings.push((m - lo, at));
                }
                (rising, hi, i_hi) = (Some(true), x, i);
            }
            _ => {}
        }
    }
    // The largest swing, the first of equal ones.
    let first = swings
        .iter()
        .enumerate()
        .fold(
            None,
            |best: Option<(usize, f64)>, (i, &(x, _))| match best {
                Some((_, b)) if b >= x => best,
                _ => Some((i, x)),
            },
        )?
        .0;
    let kept = &swings[first..];
    if kept.len() < 2 {
        return None;
    }
    let m = kept.len();
    Some(Ringing {
        log_decrement: (kept[0].0 / kept[m - 1].0).ln() / (m - 1) as f64,
        swings: m,
        period_samples: (kept[m - 1].1 - kept[0].1) as f64 / (m - 1) as f64,
    })
}

/// The UTC calendar date `YYYY-MM-DD` and time `HH:MM:SS` of a Unix time \[ns\] (the
/// proleptic Gregorian calendar, Howard Hinnant's `civil_from_days`): the catalog's date
/// partitions, the report's timestamp and the recorder's `--out 'run-{date}-{n}.mcap'`.
///
/// ```
/// // 2026-12-23 23:24:51 UTC (checked with `date -u -d @1798068291`)
/// assert_eq!(
///     hydrobench_model::bench::utc(1_798_068_291_000_000_000),
///     ("2026-12-23".to_owned(), "23:24:51".to_owned())
/// );
/// ```
pub fn utc(unix_ns: i128) -> (String, String) {
    let secs = unix_ns.div_euclid(1_000_000_000) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil from days, days since 1970-01-01.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    (
        format!("{y:04}-{m:02}-{d:02}"),
        format!("{:02}:{:02}:{:02}", rem / 3600, rem / 60 % 60, rem % 60),
    )
}

/// The keys of a recording's `run` metadata.
pub mod key {
    /// Whether the accumulator was connected: `on` or `off` ([`super::Accumulator`]).
    pub const ACCUMULATOR: &str = "accumulator";
    /// Who ran the bench.
    pub const OPERATOR: &str = "operator";
    /// Free text about the run.
    pub const NOTES: &str = "notes";
    /// The load on the boom \[kg\] (the mean of the cycles' loads for a series of loads).
    pub const LOAD_KG: &str = "load_kg";
    /// The load of each cycle \[kg\], comma-separated.
    pub const LOADS_KG: &str = "loads_kg";
    /// Oil temperature \[°C\].
    pub const T_OIL_C: &str = "t_oil_c";
    /// The stand's name (from stand.toml).
    pub const STAND: &str = "stand";
    /// Where the frames came from (`socketcan`, `candump`, `virtual-stand`, ...).
    pub const SOURCE: &str = "source";
    /// The program and version that wrote the file.
    pub const TOOL: &str = "tool";
    /// Wall-clock time at which the recorder started \[ns since the Unix epoch\]: when the
    /// recording was made, not a time base of its frames.
    pub const RECORDING_STARTED_UNIX_NS: &str = "started_unix_ns";
    /// Log time of the trace's `t_s = 0` \[ns, the frames' clock\]; without it the trace
    /// starts at the first frame. The virtual stand writes it (its frames start there).
    pub const TRACE_ORIGIN_NS: &str = "start_ns";
    /// The virtual stand's noise seed.
    pub const SEED: &str = "seed";
    /// The simulated scenario's name.
    pub const SCENARIO: &str = "scenario";
    /// The number of cycles the scenario runs.
    pub const CYCLES: &str = "cycles";
    /// The injected sensor faults (`role:from..to:error|na`, comma-separated).
    pub const FAULTS: &str = "faults";
    /// The virtual stand's plant: `twin` (the stand twin) or `model` (the paper's model).
    pub const PLANT: &str = "plant";
    /// The simulated stand's condition (`healthy`, `worn-seals=0.8`, `gas-leak=0.35`, ...).
    pub const CONDITION: &str = "condition";
    /// The stand twin's parameter file.
    pub const TWIN: &str = "twin";
    /// Oil temperature at the end of a simulated run \[°C\] (the twin heats its oil).
    pub const T_OIL_END_C: &str = "t_oil_end_c";
    /// Prefix of the per-role sensor noise keys (`noise.<role>`, in the column unit).
    pub const NOISE_PREFIX: &str = "noise.";
    /// Prefix of the per-role transducer zero error the virtual stand adds
    /// (`sensor_offset.<role>`, in the column unit).
    pub const SENSOR_OFFSET_PREFIX: &str = "sensor_offset.";
    /// The virtual stand's depressurised window before the trace's `t_s = 0` \[ms\] (pump
    /// off, pressures at 0 gauge: where a tare measures the zeros).
    pub const PRE_RUN_MS: &str = "pre_run_ms";
    /// Prefix of a transducer's calibration keys (`calibration.<role>.serial`,
    /// `.calibration_date`, `.conversion`; `acquire::calibration`).
    pub const CALIBRATION_PREFIX: &str = "calibration.";
    /// `calibration.<role>.serial`: the transducer's serial number.
    pub const CALIBRATION_SERIAL: &str = "serial";
    /// `calibration.<role>.calibration_date`: the certificate's date (YYYY-MM-DD).
    pub const CALIBRATION_DATE: &str = "calibration_date";
    /// `calibration.<role>.conversion`: the conversion applied after the DBC scaling.
    pub const CALIBRATION_CONVERSION: &str = "conversion";
    /// The name of the metadata record the recorder writes when its tare window closes
    /// (the `run` record is written when the file is created); its keys start with
    /// [`TARE_PREFIX`], and the analysis reads them as part of the run's metadata.
    pub const TARE_RECORD: &str = "tare";
    /// Prefix of the tare keys: `tare.<column>` the zero measured (e.g. `tare.p_piston_mpa`,
    /// in the column unit), `tare.<column>.samples`, `.sd`, `.drift`, and
    /// [`TARE_WINDOW_MS`], [`TARE_APPLIED`].
    pub const TARE_PREFIX: &str = "tare.";
    /// The tare window from the first frame \[ms\].
    pub const TARE_WINDOW_MS: &str = "tare.window_ms";
    /// Set by the analysis when it subtracted the tare from the role columns.
    pub const TARE_APPLIED: &str = "tare.applied";
}

/// Whether the accumulator was connected during a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Accumulator {
    /// Disconnected (`off`).
    Off,
    /// Connected (`on`).
    On,
}

impl Accumulator {
    /// `On` for true.
    pub fn from_connected(connected: bool) -> Accumulator {
        if connected {
            Accumulator::On
        } else {
            Accumulator::Off
        }
    }

    /// True for `On`.
    pub fn is_connected(self) -> bool {
        self == Accumulator::On
    }

    /// The metadata value: `on` or `off`.
    pub fn as_str(self) -> &'static str {
        match self {
            Accumulator::On => "on",
            Accumulator::Off => "off",
        }
    }

    /// The `accumulator` value of a run's metadata: `None` without the key, an error for a
    /// value other than `on` or `off`.
    pub fn from_metadata(metadata: &BTreeMap<String, String>) -> Result<Option<Accumulator>> {
        metadata
            .get(key::ACCUMULATOR)
            .map(|v| v.parse())
            .transpose()
    }
}

impl fmt::Display for Accumulator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Accumulator {
    type Err = Error;

    /// `on` or `off`, exactly (the values the recorder writes).
    fn from_str(s: &str) -> Result<Accumulator> {
        match s {
            "on" => Ok(Accumulator::On),
            "off" => Ok(Accumulator::Off),
            _ => Err(Error::RunMeta {
                key: key::ACCUMULATOR,
                value: s.to_owned(),
                expected: "on or off",
            }),
        }
    }
}

/// A run's metadata with the keys the code interprets typed; the others as text.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunMeta {
    /// [`key::OPERATOR`].
    pub operator: Option<String>,
    /// [`key::ACCUMULATOR`].
    pub accumulator: Option<Accumulator>,
    /// [`key::LOAD_KG`] \[kg\].
    pub load_kg: Option<f64>,
    /// [`key::NOTES`].
    pub notes: Option<String>,
    /// [`key::RECORDING_STARTED_UNIX_NS`]: when the recorder started (wall clock).
    pub recording_started_unix_ns: Option<u64>,
    /// [`key::TRACE_ORIGIN_NS`]: the frames' time of the trace's `t_s = 0`.
    pub trace_origin_ns: Option<u64>,
    /// Every other key, as written.
    pub extra: BTreeMap<String, String>,
}

fn number<T: std::str::FromStr>(
    key: &'static str,
    value: &str,
    expected: &'static str,
) -> Result<T> {
    value.parse().map_err(|_| Error::RunMeta {
        key,
        value: value.to_owned(),
        expected,
    })
}

impl RunMeta {
    /// Reads a run's metadata map. Errors: a typed key whose value does not parse (named
    /// with the value and what was expected).
    pub fn parse(metadata: &BTreeMap<String, String>) -> Result<RunMeta> {
        let mut meta = RunMeta {
            accumulator: Accumulator::from_metadata(metadata)?,
            ..RunMeta::default()
        };
        for (k, v) in metadata {
            match k.as_str() {
                key::ACCUMULATOR => {}
                key::OPERATOR => meta.operator = Some(v.clone()),
                key::NOTES => meta.notes = Some(v.clone()),
                key::LOAD_KG => {
                    let kg: f64 = number(key::LOAD_KG, v, "a mass in kg")?;
                    if !(kg.is_finite() && kg >= 0.0) {
                        return Err(Error::RunMeta {
                            key: key::LOAD_KG,
                            value: v.clone(),
                            expected: "a mass in kg (finite, >= 0)",
                        });
                    }
                    meta.load_kg = Some(kg);
                }
                key::RECORDING_STARTED_UNIX_NS => {
                    meta.recording_started_unix_ns = Some(number(
                        key::RECORDING_STARTED_UNIX_NS,
                        v,
                        "nanoseconds since the Unix epoch (an unsigned integer)",
                    )?);
                }
                key::TRACE_ORIGIN_NS => {
                    meta.trace_origin_ns = Some(number(
                        key::TRACE_ORIGIN_NS,
                        v,
                        "a frame time in ns (an unsigned integer)",
                    )?);
                }
                _ => {
                    meta.extra.insert(k.clone(), v.clone());
                }
            }
        }
        Ok(meta)
    }

    /// The metadata map again (the keys that are set; numbers in Rust's shortest form, as
    /// the recorder writes them).
    pub fn to_map(&self) -> BTreeMap<String, String> {
        let mut m = self.extra.clone();
        let mut put = |k: &str, v: Option<String>| {
            if let Some(v) = v {
                m.insert(k.to_owned(), v);
            }
        };
        put(key::OPERATOR, self.operator.clone());
        put(key::ACCUMULATOR, self.accumulator.map(|a| a.to_string()));
        put(key::LOAD_KG, self.load_kg.map(|v| v.to_string()));
        put(key::NOTES, self.notes.clone());
        put(
            key::RECORDING_STARTED_UNIX_NS,
            self.recording_started_unix_ns.map(|v| v.to_string()),
        );
        put(
            key::TRACE_ORIGIN_NS,
            self.trace_origin_ns.map(|v| v.to_string()),
        );
        m
    }
}

/// A series of runs: the values of the metadata keys the runs are grouped by. Shown as
/// `key=value,...` (`?` for a run without the key), or `all` when grouped by nothing.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub struct Series {
    keys: Vec<(String, Option<String>)>,
}

impl Series {
    /// The series of a run with `metadata` when grouping by the keys `by`.
    pub fn of(metadata: &BTreeMap<String, String>, by: &[String]) -> Series {
        Series {
            keys: by
                .iter()
                .map(|k| (k.clone(), metadata.get(k).cloned()))
                .collect(),
        }
    }

    /// The value of `key` in this series (`None` when not grouped by it or the runs lack it).
    pub fn value(&self, key: &str) -> Option<&str> {
        self.keys
            .iter()
            .find(|(k, _)| k == key)
            .and_then(|(_, v)| v.as_deref())
    }

    /// The accumulator setting of this series, when grouped by it and its value is `on` or
    /// `off`.
    pub fn accumulator(&self) -> Option<Accumulator> {
        self.value(key::ACCUMULATOR).and_then(|v| v.parse().ok())
    }
}

impl fmt::Display for Series {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.keys.is_empty() {
            return f.write_str("all");
        }
        for (i, (k, v)) in self.keys.iter().enumerate() {
            if i > 0 {
                f.write_str(",")?;
            }
            write!(f, "{k}={}", v.as_deref().unwrap_or("?"))?;
        }
        Ok(())
    }
}

/// As its text (`accumulator=on`).
impl Serialize for Series {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn long_metadata_decimals_read_at_four_significant_digits() {
        // 0.05 degree in radians: 0.05 * pi / 180 = 0.000872664625997...
        assert_eq!(metadata_for_people("0.0008726646259971648"), "0.0008727");
        assert_eq!(metadata_for_people("123.456789"), "123.5");
        for plain in ["LV-184A-10", "250", "0.02", "on", "1700000000000000000"] {
            assert_eq!(metadata_for_people(plain), plain);
        }
        assert_eq!(significant(0.309207, 4), "0.3092");
        assert_eq!(significant(17.93281818, 5), "17.933");
        assert_eq!(significant(-0.00001, 1), "-0.00001");
        assert_eq!(significant(-1e-14, 1), "0.000000000000", "never -0");
        assert_eq!(significant(0.0, 3), "0.00");
    }

    use super::*;

    fn map(pairs: &[(&str, &str)]) -> BTreeMap<String, String> {
        pairs
            .iter()
            .map(|(k, v)| ((*k).to_owned(), (*v).to_owned()))
            .collect()
    }

    #[test]
    fn ringing_gives_the_decrement_and_the_period_of_a_damped_oscillation() {
        // p = 10 + 2 e^(-delta t / T) cos(2 pi t / T), T = 0.35 s at 1 kHz, delta = 0.6:
        // swings shrink by e^0.6 per period, maxima 350 samples apart.
        let (period, delta) = (0.35, 0.6);
        let p: Vec<f64> = (0..3000)
            .map(|i| {
                let t = i as f64 * 1e-3;
                10.0 + 2.0
                    * (-delta * t / period).exp()
                    * (std::f64::consts::TAU * t / period).cos()
            })
            .collect();
        let r = ringing(&p, 0.05).expect("rings");
        assert!((r.log_decrement - delta).abs() < 0.01, "{r:?}");
        assert!((r.period_samples - 350.0).abs() < 2.0, "{r:?}");
        assert!(r.swings >= 5, "{r:?}");
        assert_eq!(log_decrement(&p, 0.05), Some(r.log_decrement));
    }

    #[test]
    fn run_meta_round_trips_the_recorders_metadata() -> Result<()> {
        let m = map(&[
            (key::ACCUMULATOR, "off"),
            (key::OPERATOR, "Petrov"),
            (key::NOTES, "seal replaced"),
            (key::LOAD_KG, "250"),
            (key::RECORDING_STARTED_UNIX_NS, "1700000000123456789"),
            (key::TRACE_ORIGIN_NS, "1800000000000000000"),
            (key::STAND, "LV-184A-10"),
            ("noise.p_piston", "0.02"),
        ]);
        let meta = RunMeta::parse(&m)?;
        assert_eq!(meta.accumulator, Some(Accumulator::Off));
        assert_eq!(meta.operator.as_deref(), Some("Petrov"));
        assert_eq!(meta.load_kg, Some(250.0));
        assert_eq!(
            meta.recording_started_unix_ns,
            Some(1_700_000_000_123_456_789)
        );
        assert_eq!(meta.trace_origin_ns, Some(1_800_000_000_000_000_000));
        assert_eq!(meta.extra.len(), 2);
        assert_eq!(meta.to_map(), m);
        Ok(())
    }

    #[test]
    fn bad_values_name_the_key_the_value_and_what_was_expected() {
        let cases = [
            (
                key::ACCUMULATOR,
                "yes",
                "run metadata accumulator = \"yes\", expected on or off",
            ),
            (
                key::ACCUMULATOR,
                "ON",
                "accumulator = \"ON\", expected on or off",
            ),
            (
                key::LOAD_KG,
                "heavy",
                "load_kg = \"heavy\", expected a mass in kg",
            ),
            (
                key::LOAD_KG,
                "-3",
                "load_kg = \"-3\", expected a mass in kg (finite, >= 0)",
            ),
            (
                key::TRACE_ORIGIN_NS,
                "1.5e18",
                "start_ns = \"1.5e18\", expected a frame time",
            ),
        ];
        for (k, v, needle) in cases {
            let err = RunMeta::parse(&map(&[(k, v)])).expect_err(v).to_string();
            assert!(err.contains(needle), "{err}");
        }
    }

    #[test]
    fn series_text_is_the_key_value_list() {
        let m = map(&[(key::ACCUMULATOR, "on"), (key::OPERATOR, "Ivanova")]);
        assert_eq!(Series::of(&m, &[]).to_string(), "all");
        let by = [key::ACCUMULATOR.to_owned(), key::LOAD_KG.to_owned()];
        let s = Series::of(&m, &by);
        assert_eq!(s.to_string(), "accumulator=on,load_kg=?");
        assert_eq!(s.value(key::LOAD_KG), None);
        assert_eq!(s.accumulator(), Some(Accumulator::On));
        assert_eq!(
            Series::of(&map(&[(key::ACCUMULATOR, "yes")]), &by).accumulator(),
            None
        );
    }
}

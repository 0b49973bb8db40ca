//! Per-transducer calibration in `stand.toml` (`[calibration.<role>]`): the transducer's
//! serial number, the date of its calibration certificate and the conversion the certificate
//! gives, applied by the decoder after the DBC scaling; and the run-metadata keys that record
//! it (`calibration.<role>.serial`, `.calibration_date`, `.conversion`).
//!
//! ```toml
//! [calibration.p_piston]
//! serial = "WIKA-S20-1A2B3C"
//! calibration_date = "2026-11-03"
//! gain = 1.002      # value_out = gain * value_in + offset, in the role's column unit
//! offset = -0.013
//!
//! [calibration.p_rod]
//! serial = "WIKA-S20-4D5E6F"
//! calibration_date = "2026-11-03"
//! table = [[0.0, 0.011], [10.0, 10.004], [20.0, 19.991], [40.0, 39.962]]
//! ```
//!
//! - **Where it applies**: to the role's decoded value in its column unit (MPa, rad, %,
//!   degC), after the DBC's factor and offset and the unit conversion of `[roles.*]`; the
//!   `valid` range of `[roles.*]` is checked on the calibrated value. The raw frames in
//!   `/can/*` are never changed, so the uncalibrated value stays recoverable (decode the raw
//!   frame with a stand.toml without the section).
//! - **Linear**: `gain` (default 1, not 0) and `offset` (default 0), at least one of them.
//! - **Table**: at least two `[in, out]` points, `in` strictly increasing, `out` strictly
//!   increasing or strictly decreasing (a table that is not one-to-one has no inverse, and
//!   a certificate's table never folds back); piecewise linear between the points.
//!   Outside the table the end segment is extended by at most [`TABLE_MARGIN`] of the
//!   table's input span (a transducer drifts a little past its last calibration point);
//!   beyond that the value is still extended linearly but flagged out of range: it was
//!   never calibrated, so it is not a measurement (the decoder's usual flag, the value is
//!   kept beside it).
//! - **Errors** name the key: an unknown role, a role without `[roles.<role>]`, a
//!   missing serial or date, a date that is not an ISO calendar date (`YYYY-MM-DD`), both
//!   or neither of linear and table, gain 0, a non-finite number, a non-monotonic table.
//!
//! A recording keeps its stand.toml, and readers decode it again from it: a recording made
//! without the section decodes exactly as before.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use hydrobench_model::bench::key;
use serde::Deserialize;

use crate::{Error, Result};
use hydrobench_model::trace::Role;

/// How far past its end points a table is extended before its values are flagged, as a
/// share of the table's input span (5 %: a 0..40 MPa table is trusted from -2 to 42 MPa).
pub const TABLE_MARGIN: f64 = 0.05;

/// The conversion of a calibration certificate, in the role's column unit.
#[derive(Debug, Clone, PartialEq)]
pub enum Conversion {
    /// `value_out = gain * value_in + offset`.
    Linear {
        /// Gain (not 0).
        gain: f64,
        /// Offset, in the column unit.
        offset: f64,
    },
    /// Piecewise linear through `(in, out)` points, `in` strictly increasing, `out` strictly
    /// monotonic.
    Table(Vec<(f64, f64)>),
}

/// Linear interpolation through `points` (x strictly increasing) at `x`, the end segments
/// extended.
fn interpolate(points: &[(f64, f64)], x: f64) -> f64 {
    let n = points.len();
    // the segment [i, i + 1] that holds x (the first or last for x outside)
    let i = points[1..n - 1]
        .iter()
        .position(|p| x < p.0)
        .unwrap_or(n - 2);
    let ((x0, y0), (x1, y1)) = (points[i], points[i + 1]);
    y0 + (x - x0) * (y1 - y0) / (x1 - x0)
}

impl Conversion {
    /// The calibrated value of `x`, and whether `x` lies where the conversion is calibrated
    /// (always for a linear one; within [`TABLE_MARGIN`] of a table's ends).
    pub fn apply(&self, x: f64) -> (f64, bool) {
        match self {
            Conversion::Linear { gain, offset } => (gain * x + offset, true),
            Conversion::Table(points) => {
                let (lo, hi) = (points[0].0, points[points.len() - 1].0);
                let margin = TABLE_MARGIN * (hi - lo);
                (interpolate(points, x), x >= lo - margin && x <= hi + margin)
            }
        }
    }

    /// The input that gives `y` (the inverse of [`Conversion::apply`]; the virtual stand
    /// sends it, as a transmitter with this certificate would).
    pub fn invert(&self, y: f64) -> f64 {
        match self {
            Conversion::Linear { gain, offset } => (y - offset) / gain,
            Conversion::Table(points) => {
                let mut swapped: Vec<(f64, f64)> = points.iter().map(|&(a, b)| (b, a)).collect();
                if swapped[0].0 > swapped[swapped.len() - 1].0 {
                    swapped.reverse();
                }
                interpolate(&swapped, y)
            }
        }
    }

    /// The text of the `calibration.<role>.conversion` key: `linear: out = 1.002 * in +
    /// -0.013 MPa` or `table MPa: 0 -> 0.011; 10 -> 10.004`.
    pub fn describe(&self, unit: &str) -> String {
        match self {
            Conversion::Linear { gain, offset } => {
                format!("linear: out = {gain} * in + {offset} {unit}")
            }
            Conversion::Table(points) => {
                let mut s = format!("table {unit}:");
                for (i, (a, b)) in points.iter().enumerate() {
                    let sep = if i == 0 { " " } else { "; " };
                    let _ = write!(s, "{sep}{a} -> {b}");
                }
                s
            }
        }
    }
}

/// One transducer's calibration (`[calibration.<role>]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The role it measures.
    pub role: Role,
    /// The transducer's serial number.
    pub serial: String,
    /// The date of its calibration (ISO `YYYY-MM-DD`).
    pub calibration_date: String,
    /// The certificate's conversion.
    pub conversion: Conversion,
}

impl Calibration {
    /// Its `run` metadata: `calibration.<role>.serial`, `.calibration_date`, `.conversion`.
    pub fn metadata(&self) -> BTreeMap<String, String> {
        let p = format!("{}{}.", key::CALIBRATION_PREFIX, self.role.key());
        BTreeMap::from([
            (
                format!("{p}{}", key::CALIBRATION_SERIAL),
                self.serial.clone(),
            ),
            (
                format!("{p}{}", key::CALIBRATION_DATE),
                self.calibration_date.clone(),
            ),
            (
                format!("{p}{}", key::CALIBRATION_CONVERSION),
                self.conversion.describe(self.role.column_unit()),
            ),
        ])
    }
}

/// The `run` metadata of every calibration (see [`Calibration::metadata`]).
pub fn metadata(calibrations: &[Calibration]) -> BTreeMap<String, String> {
    calibrations
        .iter()
        .flat_map(Calibration::metadata)
        .collect()
}

/// A `[calibration.<role>]` table as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCalibration {
    serial: Option<String>,
    calibration_date: Option<String>,
    gain: Option<f64>,
    offset: Option<f64>,
    table: Option<Vec<[f64; 2]>>,
}

/// True for an ISO 8601 calendar date `YYYY-MM-DD` that exists.
fn is_iso_date(s: &str) -> bool {
    let b = s.as_bytes();
    if b.len() != 10 || b[4] != b'-' || b[7] != b'-' {
        return false;
    }
    let num = |r: std::ops::Range<usize>| -> Option<u32> {
        b[r.clone()]
            .iter()
            .all(u8::is_ascii_digit)
            .then(|| s[r].parse().ok())
            .flatten()
    };
    let (Some(y), Some(m), Some(d)) = (num(0..4), num(5..7), num(8..10)) else {
        return false;
    };
    let leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    let days = match m {
        1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
        4 | 6 | 9 | 11 => 30,
        2 if leap => 29,
        2 => 28,
        _ => return false,
    };
    (1..=days).contains(&d)
}

/// Validates the `[calibration.*]` tables against the configured `roles`; in
/// [`Role::ALL`] order.
pub(crate) fn parse(
    raw: BTreeMap<String, RawCalibration>,
    roles: &[Role],
) -> Result<Vec<Calibration>> {
    let mut out = Vec::new();
    for (name, r) in raw {
        let bad = |what: String| Error::Stand(format!("[calibration.{name}] {what}"));
        let role = Role::from_key(&name).ok_or_else(|| {
            let known: Vec<_> = Role::ALL.iter().map(|r| r.key()).collect();
            bad(format!(
                "unknown role; expected one of {}",
                known.join(", ")
            ))
        })?;
        if !roles.contains(&role) {
            return Err(bad(format!(
                "calibrates a role that stand.toml does not map (no [roles.{name}])"
            )));
        }
        let serial = r
            .serial
            .filter(|s| !s.trim().is_empty())
            .ok_or_else(|| bad("serial: missing (the transducer's serial number)".into()))?;
        let calibration_date = r.calibration_date.ok_or_else(|| {
            bad("calibration_date: missing (the certificate's date, YYYY-MM-DD)".into())
        })?;
        if !is_iso_date(&calibration_date) {
            return Err(bad(format!(
                "calibration_date = \"{calibration_date}\": expected an ISO date YYYY-MM-DD"
            )));
        }
        let conversion = match (r.gain, r.offset, r.table) {
            (None, None, None) => {
                return Err(bad(
                    "no conversion: give gain/offset (linear) or table = [[in, out], ...]".into(),
                ));
            }
            (Some(_), _, Some(_)) | (_, Some(_), Some(_)) => {
                return Err(bad(
                    "both gain/offset and table: give one conversion, linear or a table".into(),
                ));
            }
            (gain, offset, None) => {
                let (gain, offset) = (gain.unwrap_or(1.0), offset.unwrap_or(0.0));
                if !gain.is_finite() || gain == 0.0 {
                    return Err(bad(format!(
                        "gain = {gain}: expected a finite number, not 0"
                    )));
                }
                if !offset.is_finite() {
                    return Err(bad(format!("offset = {offset}: expected a finite number")));
                }
                Conversion::Linear { gain, offset }
            }
            (None, None, Some(table)) => {
                if table.len() < 2 {
                    return Err(bad(format!(
                        "table: {} point(s), expected at least 2 [in, out] pairs",
                        table.len()
                    )));
                }
                if let Some((i, p)) = table
                    .iter()
                    .enumerate()
                    .find(|(_, p)| !(p[0].is_finite() && p[1].is_finite()))
                {
                    return Err(bad(format!(
                        "table point {} = [{}, {}]: expected finite numbers",
                        i + 1,
                        p[0],
                        p[1]
                    )));
                }
                let rising = table[1][1] > table[0][1];
                if let Some(i) = (1..table.len()).find(|&i| {
                    let (a, b) = (table[i - 1], table[i]);
                    !(b[0] > a[0] && (if rising { b[1] > a[1] } else { b[1] < a[1] }))
                }) {
                    return Err(bad(format!(
                        "table is not monotonic at point {}: [{}, {}] after [{}, {}] (in must increase, out increase or decrease throughout)",
                        i + 1,
                        table[i][0],
                        table[i][1],
                        table[i - 1][0],
                        table[i - 1][1]
                    )));
                }
                Conversion::Table(table.into_iter().map(|[a, b]| (a, b)).collect())
            }
        };
        out.push(Calibration {
            role,
            serial,
            calibration_date,
            conversion,
        });
    }
    out.sort_by_key(|c| c.role.index());
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stand::StandConfig;

    fn stand_with(section: &str) -> Result<StandConfig> {
        StandConfig::from_toml_str(&format!("{}\n{section}", crate::STAND_TOML))
    }

    fn stand_error(section: &str) -> String {
        stand_with(section)
            .expect_err("a bad [calibration] section")
            .to_string()
    }

    #[test]
    fn linear_conversion_by_hand() {
        let c = Conversion::Linear {
            gain: 1.002,
            offset: -0.013,
        };
        // 1.002 * 25 - 0.013 = 25.037
        let (v, ok) = c.apply(25.0);
        assert!((v - 25.037).abs() < 1e-12 && ok, "{v}");
        // (25.037 + 0.013) / 1.002 = 25
        assert!((c.invert(25.037) - 25.0).abs() < 1e-12);
        assert_eq!(c.describe("MPa"), "linear: out = 1.002 * in + -0.013 MPa");
    }

    #[test]
    fn table_conversion_by_hand_with_its_margin() {
        let c = Conversion::Table(vec![(0.0, 0.011), (10.0, 10.004), (40.0, 39.962)]);
        // on a point
        assert_eq!(c.apply(10.0), (10.004, true));
        // 25 is half way from 10 to 40: 10.004 + 0.5 * (39.962 - 10.004) = 24.983
        let (v, ok) = c.apply(25.0);
        assert!((v - 24.983).abs() < 1e-12 && ok, "{v}");
        // below the table, within 5 % of the 40 MPa span (2 MPa): the first segment extended,
        // 0.011 + (-1) * (10.004 - 0.011) / 10 = 0.011 - 0.9993 = -0.9883
        let (v, ok) = c.apply(-1.0);
        assert!((v + 0.9883).abs() < 1e-12 && ok, "{v}");
        // beyond the margin (42 MPa): extended but flagged
        // 39.962 + 3 * (39.962 - 10.004) / 30 = 39.962 + 2.9958 = 42.9578
        let (v, ok) = c.apply(43.0);
        assert!((v - 42.9578).abs() < 1e-12 && !ok, "{v}");
        // at the margin's edge, 42 MPa: 39.962 + 2 * 0.9986 = 41.9592, still calibrated
        assert!((c.apply(42.0).0 - 41.9592).abs() < 1e-12 && c.apply(42.0).1);
        // the inverse through the swapped table
        assert!((c.invert(24.983) - 25.0).abs() < 1e-12);
        assert_eq!(
            c.describe("MPa"),
            "table MPa: 0 -> 0.011; 10 -> 10.004; 40 -> 39.962"
        );
        let falling = Conversion::Table(vec![(0.0, 10.0), (10.0, 0.0)]);
        assert!((falling.apply(2.5).0 - 7.5).abs() < 1e-12);
        assert!((falling.invert(7.5) - 2.5).abs() < 1e-12);
    }

    #[test]
    fn calibrations_are_parsed_and_recorded_in_the_metadata() -> Result<()> {
        let stand = stand_with(
            "[calibration.p_rod]\nserial = \"B-2\"\ncalibration_date = \"2024-02-29\"\ntable = [[0, 0.011], [40, 39.962]]\n\
             [calibration.p_piston]\nserial = \"A-1\"\ncalibration_date = \"2026-11-03\"\ngain = 1.002\noffset = -0.013\n",
        )?;
        let roles: Vec<Role> = stand.calibration.iter().map(|c| c.role).collect();
        assert_eq!(roles, [Role::PPiston, Role::PRod], "Role::ALL order");
        let m = metadata(&stand.calibration);
        assert_eq!(m["calibration.p_piston.serial"], "A-1");
        assert_eq!(m["calibration.p_piston.calibration_date"], "2026-11-03");
        assert_eq!(
            m["calibration.p_piston.conversion"],
            "linear: out = 1.002 * in + -0.013 MPa"
        );
        assert_eq!(
            m["calibration.p_rod.conversion"],
            "table MPa: 0 -> 0.011; 40 -> 39.962"
        );
        assert_eq!(m.len(), 6);
        // the repository's stand.toml has none
        assert!(
            StandConfig::from_toml_str(crate::STAND_TOML)?
                .calibration
                .is_empty()
        );
        Ok(())
    }

    #[test]
    fn bad_calibrations_name_the_key() {
        let head = "[calibration.p_piston]\nserial = \"A\"\ncalibration_date = \"2026-11-03\"\n";
        for (section, expected) in [
            (
                "[calibration.p_tank]\nserial = \"A\"\ncalibration_date = \"2026-11-03\"\ngain = 1.0\n".to_owned(),
                "[calibration.p_tank] unknown role",
            ),
            (format!("{head}gain = 0.0\n"), "[calibration.p_piston] gain = 0"),
            (format!("{head}gain = nan\n"), "[calibration.p_piston] gain = NaN"),
            (format!("{head}offset = inf\n"), "[calibration.p_piston] offset = inf"),
            (head.to_string(), "[calibration.p_piston] no conversion"),
            (
                format!("{head}gain = 1.0\ntable = [[0, 0], [1, 1]]\n"),
                "[calibration.p_piston] both gain/offset and table",
            ),
            (
                format!("{head}table = [[0, 0], [10, 10], [5, 20]]\n"),
                "[calibration.p_piston] table is not monotonic at point 3",
            ),
            (
                format!("{head}table = [[0, 0], [10, 10], [20, 5]]\n"),
                "[calibration.p_piston] table is not monotonic at point 3",
            ),
            (
                format!("{head}table = [[0, 0]]\n"),
                "[calibration.p_piston] table: 1 point(s)",
            ),
            (
                format!("{head}table = [[0, 0], [1, inf]]\n"),
                "[calibration.p_piston] table point 2 = [1, inf]",
            ),
            (
                "[calibration.p_piston]\ncalibration_date = \"2026-11-03\"\ngain = 1.0\n".into(),
                "[calibration.p_piston] serial: missing",
            ),
            (
                "[calibration.p_piston]\nserial = \"A\"\ncalibration_date = \"2026-02-29\"\ngain = 1.0\n".into(),
                "[calibration.p_piston] calibration_date = \"2026-02-29\"",
            ),
            (
                "[calibration.p_piston]\nserial = \"A\"\ncalibration_date = \"03.11.2026\"\ngain = 1.0\n".into(),
                "[calibration.p_piston] calibration_date = \"03.11.2026\"",
            ),
        ] {
            let e = stand_error(&section);
            assert!(e.contains(expected), "{section}: {e}");
        }
        let e = StandConfig::from_toml_str(
            "[stand]\nname = \"x\"\n[calibration.p_rod]\nserial = \"A\"\ncalibration_date = \"2026-11-03\"\ngain = 1.0\n",
        )
        .expect_err("p_rod not mapped");
        assert!(e.to_string().contains("no [roles.p_rod]"), "{e}");
    }
}

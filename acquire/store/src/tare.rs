//! The tare: the zero of the named pressure transducers, measured at the start of a
//! recording with the pump off and the system depressurised (`record --tare p_piston,p_rod
//! [--tare-ms 2000]`, also on `import` and `sim --out`).
//!
//! During the first `window` of frame time (from the recording's first frame) the [`Meter`]
//! collects each named role's decoded values (after any `[calibration.<role>]`); at the first
//! frame past the window it decides. The zero of a role is the mean of its samples; the tare
//! is refused, naming the role and the figure, when
//!
//! - fewer than [`MIN_SAMPLES`] samples carried a value (a silent or faulty transducer, a
//!   window too short for its rate);
//! - the signal is not still: its standard deviation is above [`MAX_SD_MPA`] or its drift
//!   (the mean of the window's last quarter less the mean of its first quarter) above
//!   [`MAX_DRIFT_MPA`] (the pump running, a valve moving, a line still bleeding down);
//! - the signal does not change at all (every sample the same: a frozen value, or a signal
//!   clipped at the bottom of its range, as an unsigned DBC signal or a 4-20 mA loop clips a
//!   negative zero error: its zero would read 0);
//! - the zero is implausibly large for a gauge transducer: more than [`MAX_ZERO_SHARE`] of
//!   the role's `valid` span in stand.toml (a line that is still pressurised, or a broken
//!   transducer; either way not a zero error to subtract).
//!
//! Samples flagged out of range are used (their value is kept): a transducer at zero gauge
//! reads a little below 0 half of the time, and leaving those out would bias the mean
//! upwards. Samples flagged as sensor error or not available have no value and are skipped.
//!
//! The recording's decoded values stay as measured; the tare goes into the `tare` metadata
//! record ([`Tare::metadata`], keys under `hydrobench_model::bench::key::TARE_PREFIX`) and
//! the analysis subtracts it when it loads the recording.

use std::collections::BTreeMap;

use hydrobench_model::bench::key;

use crate::{Error, Result};
use hydrobench_can::decode::{Sample, SampleStatus};
use hydrobench_can::stand::{Role, StandConfig};

/// The default tare window \[ms\].
pub const DEFAULT_WINDOW_MS: u64 = 2000;
/// The fewest samples with a value a role needs in the window. The zero's standard error
/// is SD / sqrt(n): with n >= 100 and SD <= [`MAX_SD_MPA`] it is at most 0.005 MPa; the
/// stand's 1 kHz transducers give 2000 in the default window.
pub const MIN_SAMPLES: usize = 100;
/// The largest standard deviation of a still signal \[MPa\]: 2.5 times the transducers'
/// noise (0.02 MPa SD, 0.05 % of their 40 MPa span, the virtual stand's default noise). The
/// pump's ripple and any movement of the boom are tenths of an MPa and more.
pub const MAX_SD_MPA: f64 = 0.05;
/// The largest drift over the window \[MPa\] (last quarter's mean less first quarter's). For
/// a still signal with SD s and n samples, that difference has a standard error of
/// s * sqrt(8 / n) = 0.0013 MPa (s = 0.02, n = 2000): the limit is 16 standard errors, so
/// noise never trips it, while a line bleeding down by 0.02 MPa in 2 s (which would bias the
/// zero by about half that) does.
pub const MAX_DRIFT_MPA: f64 = 0.02;
/// The largest plausible zero, as a share of the role's `valid` span (2.5 %: 1 MPa for the
/// stand's 0..40 MPa transducers). Industrial gauge transmitters are specified to a zero
/// tolerance of 0.1..0.5 % of their span and drift by about 0.1..0.2 % a year; a larger
/// reading with the pump off is pressure trapped in the line or a failed transducer.
pub const MAX_ZERO_SHARE: f64 = 0.025;

/// One role's measured zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zero {
    /// The role.
    pub role: Role,
    /// The zero: the mean of its samples, in the column unit (MPa).
    pub offset: f64,
    /// Samples used.
    pub samples: usize,
    /// Their standard deviation.
    pub sd: f64,
    /// Last quarter's mean less first quarter's.
    pub drift: f64,
}

/// The tare of a recording: the window and the zero of each named role.
#[derive(Debug, Clone, PartialEq)]
pub struct Tare {
    /// The window from the first frame \[ms\].
    pub window_ms: u64,
    /// One zero per named role, in the order named.
    pub zeros: Vec<Zero>,
}

impl Tare {
    /// The `tare` metadata record: `tare.window_ms`, and per role `tare.<column>` (the zero
    /// to subtract), `tare.<column>.samples`, `.sd` and `.drift`.
    pub fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert(key::TARE_WINDOW_MS.to_owned(), self.window_ms.to_string());
        for z in &self.zeros {
            let p = format!("{}{}", key::TARE_PREFIX, z.role.column());
            m.insert(p.clone(), z.offset.to_string());
            m.insert(format!("{p}.samples"), z.samples.to_string());
            m.insert(format!("{p}.sd"), z.sd.to_string());
            m.insert(format!("{p}.drift"), z.drift.to_string());
        }
        m
    }
}

/// The zeros a tare record (or a run's metadata that holds its keys) gives, by role: the
/// `tare.<column>` keys. An unreadable value is an error naming the key.
pub fn offsets(metadata: &BTreeMap<String, String>) -> Result<Vec<(Role, f64)>> {
    let mut out = Vec::new();
    for r in Role::ALL {
        let k = format!("{}{}", key::TARE_PREFIX, r.column());
        if let Some(v) = metadata.get(&k) {
            let x = v
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    Error::Recording(format!("metadata {k} = {v:?}: expected a number"))
                })?;
            out.push((r, x));
        }
    }
    Ok(out)
}

/// Which roles to tare and for how long.
#[derive(Debug, Clone, PartialEq)]
pub struct TareSpec {
    /// The roles (pressures only), in the order named.
    pub roles: Vec<Role>,
    /// The window \[ms\] from the first frame.
    pub window_ms: u64,
}

impl TareSpec {
    /// `p_piston,p_rod` and the window; errors name the role (`--tare` is for the pressure
    /// transducers: a gauge pressure is 0 with the pump off, an angle or a temperature has no
    /// such known value).
    pub fn parse(roles: &str, window_ms: u64) -> Result<TareSpec> {
        let bad = |reason: String| Error::Tare(format!("--tare {roles:?}: {reason}"));
        let mut out: Vec<Role> = Vec::new();
        for name in roles.split(',').map(str::trim) {
            let role = Role::from_key(name).ok_or_else(|| {
                let known: Vec<&str> = pressure_roles().map(Role::key).collect();
                bad(format!(
                    "unknown role {name:?}; expected pressure roles from {}",
                    known.join(", ")
                ))
            })?;
            if role.column_unit() != "MPa" {
                return Err(bad(format!(
                    "{name} is not a pressure: only gauge pressures have a known zero (pump off, system depressurised)"
                )));
            }
            if out.contains(&role) {
                return Err(bad(format!("{name} named twice")));
            }
            out.push(role);
        }
        if window_ms == 0 {
            return Err(Error::Tare(
                "--tare-ms 0: expected a window of at least 1 ms".into(),
            ));
        }
        Ok(TareSpec {
            roles: out,
            window_ms,
        })
    }
}

fn pressure_roles() -> impl Iterator<Item = Role> {
    Role::ALL.into_iter().filter(|r| r.column_unit() == "MPa")
}

/// Measures a [`TareSpec`] on the frames of a recording as they are written.
#[derive(Debug, Clone)]
pub struct Meter {
    spec: TareSpec,
    /// The largest plausible zero per role (same order as `spec.roles`).
    max_zero: Vec<f64>,
    /// The values per role, in frame order.
    values: Vec<Vec<f64>>,
    start_ns: Option<u64>,
}

impl Meter {
    /// A meter for `spec` on `stand` (every role must be mapped by stand.toml).
    pub fn new(spec: TareSpec, stand: &StandConfig) -> Result<Meter> {
        let mut max_zero = Vec::new();
        for r in &spec.roles {
            let map = stand.role(*r).ok_or_else(|| {
                Error::Tare(format!(
                    "--tare {}: stand.toml maps no [roles.{}]",
                    r.key(),
                    r.key()
                ))
            })?;
            max_zero.push(MAX_ZERO_SHARE * (map.valid.1 - map.valid.0));
        }
        Ok(Meter {
            values: vec![Vec::new(); spec.roles.len()],
            spec,
            max_zero,
            start_ns: None,
        })
    }

    /// The window \[ms\].
    pub fn window_ms(&self) -> u64 {
        self.spec.window_ms
    }

    /// True when a frame at `t_ns` is past the window (the decision is due).
    pub fn closes_at(&self, t_ns: u64) -> bool {
        self.start_ns
            .is_some_and(|s| t_ns.saturating_sub(s) >= self.spec.window_ms * 1_000_000)
    }

    /// Takes the samples of a frame at `t_ns` inside the window (the first frame starts it).
    pub fn push(&mut self, t_ns: u64, samples: &[Sample]) {
        self.start_ns.get_or_insert(t_ns);
        for s in samples {
            let Some(role) = s.role else { continue };
            let Some(i) = self.spec.roles.iter().position(|r| *r == role) else {
                continue;
            };
            let has_value = matches!(s.status, SampleStatus::Valid | SampleStatus::OutOfRange);
            if has_value && s.value.is_finite() {
                self.values[i].push(s.value);
            }
        }
    }

    /// The tare, or why it is refused (`complete`: the window closed; else the recording
    /// ended inside it).
    pub fn decide(&self, complete: bool) -> Result<Tare> {
        let window_ms = self.spec.window_ms;
        if !complete {
            return Err(Error::Tare(format!(
                "the recording ended inside the {window_ms} ms tare window"
            )));
        }
        let mut zeros = Vec::new();
        let mut refusals = Vec::new();
        for (i, role) in self.spec.roles.iter().enumerate() {
            let v = &self.values[i];
            let name = role.key();
            let n = v.len();
            if n < MIN_SAMPLES {
                refusals.push(format!(
                    "{name}: {n} samples with a value in the {window_ms} ms window, at least {MIN_SAMPLES} needed"
                ));
                continue;
            }
            let mean = v.iter().sum::<f64>() / n as f64;
            let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
            let q = n / 4;
            let quarter_mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
            let drift = quarter_mean(&v[n - q..]) - quarter_mean(&v[..q]);
            if sd == 0.0 {
                refusals.push(format!(
                    "{name} does not change at all over {window_ms} ms ({mean} MPa in all {n} samples): a frozen value, or a signal clipped at the bottom of its range (a negative zero error that an unsigned signal cannot carry); no transducer is free of noise"
                ));
            } else if sd > MAX_SD_MPA {
                refusals.push(format!(
                    "{name} is not still: SD {sd:.4} MPa over {window_ms} ms, limit {MAX_SD_MPA} MPa"
                ));
            } else if drift.abs() > MAX_DRIFT_MPA {
                refusals.push(format!(
                    "{name} is not still: it drifts {drift:+.4} MPa over {window_ms} ms (last quarter less first), limit {MAX_DRIFT_MPA} MPa"
                ));
            } else if mean.abs() > self.max_zero[i] {
                refusals.push(format!(
                    "{name} reads {mean:.4} MPa: more than a gauge transducer's zero can be ({} MPa, {} % of its valid span); is the line still pressurised?",
                    self.max_zero[i],
                    MAX_ZERO_SHARE * 100.0
                ));
            }
            zeros.push(Zero {
                role: *role,
                offset: mean,
                samples: n,
                sd,
                drift,
            });
        }
        if !refusals.is_empty() {
            return Err(Error::Tare(format!(
                "{} (the tare needs the pump off and the system depressurised during the first {window_ms} ms)",
                refusals.join("; ")
            )));
        }
        Ok(Tare { window_ms, zeros })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hydrobench_model::noise::Rng;

    fn sample(role: Role, value: f64, status: SampleStatus) -> Sample {
        Sample {
            t_ns: 0,
            message: 0,
            signal: 0,
            role: Some(role),
            value,
            raw: 0,
            status,
        }
    }

    fn meter(roles: &str) -> Meter {
        let stand = StandConfig::from_toml_str(hydrobench_can::STAND_TOML).expect("stand.toml");
        Meter::new(TareSpec::parse(roles, 2000).expect("spec"), &stand).expect("meter")
    }

    /// 2000 samples at 1 kHz of `f(i) + sd * N(0, 1)` on p_piston.
    fn measured(f: impl Fn(usize) -> f64, sd: f64) -> Result<Tare> {
        let mut m = meter("p_piston");
        let mut rng = Rng::new(7);
        for i in 0..2000u64 {
            let t = i * 1_000_000;
            let v = f(i as usize) + sd * rng.normal();
            let status = if v < 0.0 {
                SampleStatus::OutOfRange
            } else {
                SampleStatus::Valid
            };
            assert!(!m.closes_at(t));
            m.push(t, &[sample(Role::PPiston, v, status)]);
        }
        assert!(m.closes_at(2_000_000_000));
        m.decide(true)
    }

    #[test]
    fn a_still_signal_gives_its_mean_and_the_record_keys() -> Result<()> {
        let t = measured(|_| 0.15, 0.02)?;
        let z = t.zeros[0];
        // the mean of 2000 samples with SD 0.02 is within 5 SD / sqrt(n) = 0.0022 of 0.15
        assert!((z.offset - 0.15).abs() < 0.0022, "{}", z.offset);
        assert!((z.sd - 0.02).abs() < 0.002, "{}", z.sd);
        assert_eq!(z.samples, 2000);
        let m = t.metadata();
        assert_eq!(m["tare.window_ms"], "2000");
        assert_eq!(m["tare.p_piston_mpa.samples"], "2000");
        assert_eq!(offsets(&m)?, vec![(Role::PPiston, z.offset)]);
        // a zero at 0 gauge: the samples below 0 (flagged out of range) count, so no bias
        let z0 = measured(|_| 0.0, 0.02)?.zeros[0];
        assert!(z0.offset.abs() < 0.0022, "{}", z0.offset);
        Ok(())
    }

    #[test]
    fn a_signal_that_is_not_still_is_refused() {
        // pump running: 0.2 MPa SD ripple
        let e = measured(|_| 3.0, 0.2).expect_err("noisy").to_string();
        assert!(e.contains("p_piston is not still: SD 0.2"), "{e}");
        // bleeding down 0.05 MPa over the window: the quarters' means differ by
        // 0.05 * 1500 / 2000 = 0.0375 MPa (their centres are 1500 samples apart), give or take
        // 0.001 * sqrt(8 / 2000) = 0.00006 of noise
        let e = measured(|i| 0.2 - 0.05 * i as f64 / 2000.0, 0.001)
            .expect_err("drifting")
            .to_string();
        assert!(e.contains("drifts -0.037"), "{e}");
        // still, but 1.5 MPa: trapped pressure, not a zero (limit 2.5 % of 40 MPa = 1 MPa)
        let e = measured(|_| 1.5, 0.02)
            .expect_err("pressurised")
            .to_string();
        assert!(
            e.contains("p_piston reads 1.50") && e.contains("(1 MPa"),
            "{e}"
        );
        // the limits are just above a still signal's figures: 0.04 SD and 0.9 MPa pass
        assert!(measured(|_| 0.9, 0.04).is_ok());
        // clipped at 0 (a negative zero error an unsigned signal cannot send): all samples 0
        let e = measured(|_| 0.0, 0.0).expect_err("clipped").to_string();
        assert!(e.contains("p_piston does not change at all"), "{e}");
    }

    #[test]
    fn too_few_samples_or_an_unfinished_window_are_refused() {
        let mut m = meter("p_piston,p_rod");
        for i in 0..99u64 {
            m.push(
                i * 1_000_000,
                &[
                    sample(Role::PPiston, 0.1, SampleStatus::Valid),
                    sample(Role::PRod, f64::NAN, SampleStatus::Error),
                ],
            );
        }
        let e = m.decide(true).expect_err("99 samples").to_string();
        assert!(e.contains("p_piston: 99 samples"), "{e}");
        assert!(e.contains("p_rod: 0 samples"), "{e}");
        let e = m.decide(false).expect_err("unfinished").to_string();
        assert!(e.contains("ended inside the 2000 ms tare window"), "{e}");
    }

    #[test]
    fn only_pressure_roles_can_be_tared() {
        let e = TareSpec::parse("p_piston,phi", 2000).expect_err("phi");
        assert!(e.to_string().contains("phi is not a pressure"), "{e}");
        let e = TareSpec::parse("p_tank", 2000).expect_err("unknown");
        assert!(e.to_string().contains("unknown role \"p_tank\""), "{e}");
        let e = TareSpec::parse("p_rod,p_rod", 2000).expect_err("twice");
        assert!(e.to_string().contains("p_rod named twice"), "{e}");
        assert!(TareSpec::parse("p_rod", 0).is_err());
    }
}

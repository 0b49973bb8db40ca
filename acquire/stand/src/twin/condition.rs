//! Conditions of the stand: a healthy stand, or one fault with a severity, applied to the
//! twin's parameters (and the stand's design data where the fault is there: the
//! accumulator's precharge, the damper's bore, the leakage).

use std::fmt;
use std::str::FromStr;

use hydrobench_model::params::Params;

use super::params::TwinParams;
use crate::{Error, Result};

/// A fault of the stand, in [`Condition::Faulty`] with its severity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// Worn cylinder seals: their friction falls by 85 % x severity (the ringing after a
    /// stop is damped less, its log decrement falls below the paper's repair limit 0.533)
    /// and they let air into the oil (air fraction + 3 % x severity: the line is softer,
    /// the ringing period grows, as the paper says of worn seals).
    WornSeals,
    /// The accumulator's gas leaks: precharge P0 down by the severity (a fraction).
    GasLeak,
    /// Internal leakage (worn piston seal, valve): a_y up by 1 + 9 x severity.
    InternalLeak,
    /// The damper (throttle 22) clogged: its effective bore down by the severity.
    CloggedDamper,
}

impl Fault {
    /// Every fault, in the order the help lists them.
    pub const ALL: [Fault; 4] = [
        Fault::WornSeals,
        Fault::GasLeak,
        Fault::InternalLeak,
        Fault::CloggedDamper,
    ];

    /// The name on the command line and in the run metadata.
    pub fn name(self) -> &'static str {
        match self {
            Fault::WornSeals => "worn-seals",
            Fault::GasLeak => "gas-leak",
            Fault::InternalLeak => "internal-leak",
            Fault::CloggedDamper => "clogged-damper",
        }
    }

    /// The severity a bare name takes.
    pub fn default_severity(self) -> f64 {
        match self {
            Fault::WornSeals => 0.8,
            Fault::GasLeak => 0.35,
            Fault::InternalLeak => 0.5,
            Fault::CloggedDamper => 0.5,
        }
    }
}

/// The stand's condition: healthy, or one fault with a severity in (0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Condition {
    /// The twin as its parameter file describes it.
    #[default]
    Healthy,
    /// One fault.
    Faulty {
        /// What is wrong.
        fault: Fault,
        /// How much, in (0, 1] (see [`Fault`]).
        severity: f64,
    },
}

impl Condition {
    /// The names accepted by [`Condition::from_str`], for messages.
    pub fn known() -> String {
        let mut names = vec!["healthy"];
        names.extend(Fault::ALL.iter().map(|f| f.name()));
        names.join(", ")
    }

    /// `params` and `twin` with the fault applied.
    pub fn apply(&self, params: &Params, twin: &TwinParams) -> Result<(Params, TwinParams)> {
        let mut params = params.clone();
        let mut twin = twin.clone();
        let Condition::Faulty { fault, severity: s } = *self else {
            return Ok((params, twin));
        };
        let model = |e: hydrobench_model::Error| Error::Twin {
            file: "condition".into(),
            reason: format!("{self}: {e}"),
        };
        match fault {
            Fault::WornSeals => {
                let keep = 1.0 - 0.85 * s;
                for key in ["F_c0", "f_cp", "b_visc"] {
                    let v = twin.get(key).unwrap_or(0.0);
                    twin.set_unchecked(key, v * keep)?;
                }
                twin.set_unchecked("air_fraction", twin.air_fraction + 0.03 * s)?;
            }
            // Faults move the plant outside the design file's fit bounds on purpose.
            Fault::GasLeak => {
                let v = params.p0 * (1.0 - s);
                set_model(&mut params, "P0", v).map_err(model)?
            }
            Fault::InternalLeak => {
                let v = params.a_y * (1.0 + 9.0 * s);
                set_model(&mut params, "a_y", v).map_err(model)?
            }
            Fault::CloggedDamper => {
                let v = params.d_ak * (1.0 - s);
                set_model(&mut params, "d_ak", v).map_err(model)?
            }
        }
        Ok((params, twin))
    }
}

/// Sets a design value of the plant: widens the entry's fit bounds to take it (a fault is
/// outside the design range on purpose), then sets it with the model's checks.
fn set_model(params: &mut Params, key: &str, value: f64) -> hydrobench_model::Result<()> {
    params.widen_bounds(key, value)?;
    params.set(key, value)
}

impl fmt::Display for Condition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Condition::Healthy => f.write_str("healthy"),
            Condition::Faulty { fault, severity } => write!(f, "{}={severity}", fault.name()),
        }
    }
}

impl FromStr for Condition {
    type Err = Error;

    fn from_str(s: &str) -> Result<Condition> {
        let (name, severity) = match s.split_once('=') {
            Some((n, v)) => (n.trim(), Some(v.trim())),
            None => (s.trim(), None),
        };
        let bad = |reason: String| Error::Twin {
            file: "--condition".into(),
            reason,
        };
        if name == "healthy" {
            return match severity {
                None => Ok(Condition::Healthy),
                Some(_) => Err(bad("`healthy` takes no severity".into())),
            };
        }
        let fault = Fault::ALL
            .into_iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| {
                bad(format!(
                    "unknown condition `{name}` (known: {})",
                    Condition::known()
                ))
            })?;
        let severity = match severity {
            None => fault.default_severity(),
            Some(v) => v.parse::<f64>().map_err(|_| {
                bad(format!(
                    "severity of `{name}` must be a number in (0, 1], found `{v}`"
                ))
            })?,
        };
        // A gas leak of 1 leaves no precharge, a damper clogged by 1 no bore: not a stand.
        let open_top = matches!(fault, Fault::GasLeak | Fault::CloggedDamper);
        if !(severity > 0.0 && severity <= 1.0) || (open_top && severity >= 1.0) {
            return Err(bad(format!(
                "severity of `{name}` must lie in (0, 1{}, found {severity}",
                if open_top { ")" } else { "]" }
            )));
        }
        Ok(Condition::Faulty { fault, severity })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conditions_parse_with_and_without_severity() {
        assert_eq!(
            "healthy".parse::<Condition>().ok(),
            Some(Condition::Healthy)
        );
        assert_eq!(
            "gas-leak=0.35".parse::<Condition>().ok(),
            Some(Condition::Faulty {
                fault: Fault::GasLeak,
                severity: 0.35
            })
        );
        assert_eq!(
            "worn-seals".parse::<Condition>().ok(),
            Some(Condition::Faulty {
                fault: Fault::WornSeals,
                severity: 0.8
            })
        );
        let e = "rusty-pump"
            .parse::<Condition>()
            .expect_err("unknown condition")
            .to_string();
        assert!(e.contains("unknown condition `rusty-pump`"), "{e}");
        assert!(
            e.contains("healthy, worn-seals, gas-leak, internal-leak, clogged-damper"),
            "{e}"
        );
        for bad in [
            "gas-leak=1.2",
            "gas-leak=0",
            "gas-leak=x",
            "clogged-damper=1",
        ] {
            assert!(bad.parse::<Condition>().is_err(), "{bad}");
        }
    }

    #[test]
    fn faults_move_the_named_parameters() -> Result<()> {
        let params = Params::lv184a10().map_err(|e| Error::Twin {
            file: "".into(),
            reason: e.to_string(),
        })?;
        let twin = TwinParams::lv184a10_stand()?;
        let (p, _) = "gas-leak=0.35"
            .parse::<Condition>()?
            .apply(&params, &twin)?;
        assert!((p.p0 - 0.65 * params.p0).abs() < 1e-6);
        let (p, _) = "clogged-damper=0.5"
            .parse::<Condition>()?
            .apply(&params, &twin)?;
        assert!((p.d_ak - 0.5 * params.d_ak).abs() < 1e-12);
        let (p, _) = "internal-leak=1"
            .parse::<Condition>()?
            .apply(&params, &twin)?;
        assert!((p.a_y - 10.0 * params.a_y).abs() < 1e-24);
        let (_, t) = "worn-seals=1".parse::<Condition>()?.apply(&params, &twin)?;
        assert!((t.f_c0 - 0.15 * twin.f_c0).abs() < 1e-9);
        assert!((t.air_fraction - (twin.air_fraction + 0.03)).abs() < 1e-12);
        Ok(())
    }
}

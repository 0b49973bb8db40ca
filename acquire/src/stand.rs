//! `stand.toml`: which DBC signal feeds each trace role, its unit and valid range.

use std::collections::BTreeMap;

use hydrobench_model::trace;
use serde::Deserialize;

use crate::{Error, Result};

/// A measured quantity of the stand; every recorded trace column is a role plus a unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Role {
    /// Pressure in the boom cylinder's piston-side line.
    PPiston,
    /// Pressure on the boom cylinder's rod side.
    PRod,
    /// Accumulator pressure.
    PAccumulator,
    /// Pump outlet pressure.
    PPump,
    /// Boom angle.
    Phi,
    /// Directional valve command.
    Valve,
    /// Oil temperature.
    TOil,
}

impl Role {
    /// Every role, in the trace's display order.
    pub const ALL: [Role; 7] = [
        Role::Phi,
        Role::PPiston,
        Role::PRod,
        Role::PAccumulator,
        Role::PPump,
        Role::Valve,
        Role::TOil,
    ];

    /// The key in `stand.toml` (`p_piston`, `phi`, ...).
    pub fn key(&self) -> &'static str {
        match self {
            Role::PPiston => "p_piston",
            Role::PRod => "p_rod",
            Role::PAccumulator => "p_accumulator",
            Role::PPump => "p_pump",
            Role::Phi => "phi",
            Role::Valve => "valve",
            Role::TOil => "t_oil",
        }
    }

    /// The trace column this role fills (constants of `hydrobench_model::trace`).
    pub fn column(&self) -> &'static str {
        match self {
            Role::PPiston => trace::P_PISTON_MPA,
            Role::PRod => trace::P_ROD_MPA,
            Role::PAccumulator => trace::P_ACCUMULATOR_MPA,
            Role::PPump => trace::P_PUMP_MPA,
            Role::Phi => trace::PHI_RAD,
            Role::Valve => trace::VALVE_PCT,
            Role::TOil => trace::T_OIL_C,
        }
    }

    /// The unit of the column's values: `MPa`, `rad`, `%` or `degC`.
    pub fn column_unit(&self) -> &'static str {
        match self {
            Role::PPiston | Role::PRod | Role::PAccumulator | Role::PPump => "MPa",
            Role::Phi => "rad",
            Role::Valve => "%",
            Role::TOil => "degC",
        }
    }

    /// The role for a `stand.toml` key.
    pub fn from_key(key: &str) -> Option<Role> {
        Role::ALL.into_iter().find(|r| r.key() == key)
    }

    /// Factor from a DBC signal unit to this role's column unit, if the pair is known.
    pub fn factor_from(&self, dbc_unit: &str) -> Option<f64> {
        match (self.column_unit(), dbc_unit) {
            ("MPa", "MPa") => Some(1.0),
            ("MPa", "bar") => Some(0.1),
            ("MPa", "kPa") => Some(1e-3),
            ("MPa", "Pa") => Some(1e-6),
            ("rad", "rad") => Some(1.0),
            ("rad", "deg") => Some(std::f64::consts::PI / 180.0),
            ("%", "%") => Some(1.0),
            ("degC", "degC" | "°C" | "C") => Some(1.0),
            _ => None,
        }
    }
}

/// Where one role comes from and what values are valid.
#[derive(Debug, Clone, PartialEq)]
pub struct RoleMap {
    /// The role.
    pub role: Role,
    /// DBC message name.
    pub message: String,
    /// DBC signal name within the message.
    pub signal: String,
    /// The DBC signal's unit as declared in stand.toml (checked against the DBC).
    pub unit: String,
    /// Multiplier from the DBC unit to the column unit (`pi/180` for deg -> rad).
    pub to_column: f64,
    /// Valid range \[min, max\] in the column unit.
    pub valid: (f64, f64),
}

/// The parsed and validated `stand.toml`.
#[derive(Debug, Clone, PartialEq)]
pub struct StandConfig {
    /// Stand name (goes into the `run` metadata record).
    pub name: String,
    /// Free text.
    pub description: String,
    /// One entry per configured role, in [`Role::ALL`] order.
    pub roles: Vec<RoleMap>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStand {
    stand: RawInfo,
    #[serde(default)]
    roles: BTreeMap<String, RawRole>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInfo {
    name: String,
    #[serde(default)]
    description: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRole {
    message: String,
    signal: String,
    unit: String,
    valid: [f64; 2],
}

impl StandConfig {
    /// Parses and validates `stand.toml` text.
    pub fn from_toml_str(text: &str) -> Result<StandConfig> {
        let raw: RawStand = toml::from_str(text).map_err(|e| Error::Stand(e.to_string()))?;
        let mut roles = Vec::new();
        for (key, r) in raw.roles {
            let role = Role::from_key(&key).ok_or_else(|| {
                let known: Vec<_> = Role::ALL.iter().map(|r| r.key()).collect();
                Error::Stand(format!(
                    "unknown role [roles.{key}]; expected one of {}",
                    known.join(", ")
                ))
            })?;
            let to_column = role.factor_from(&r.unit).ok_or_else(|| {
                Error::Stand(format!(
                    "[roles.{key}] unit \"{}\" cannot be converted to the column unit {} of {}",
                    r.unit,
                    role.column_unit(),
                    role.column()
                ))
            })?;
            let [lo, hi] = r.valid;
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(Error::Stand(format!(
                    "[roles.{key}] valid = [{lo}, {hi}]: expected finite min < max"
                )));
            }
            roles.push(RoleMap {
                role,
                message: r.message,
                signal: r.signal,
                unit: r.unit,
                to_column,
                valid: (lo, hi),
            });
        }
        roles.sort_by_key(|m| Role::ALL.iter().position(|r| *r == m.role));
        Ok(StandConfig {
            name: raw.stand.name,
            description: raw.stand.description,
            roles,
        })
    }

    /// The mapping of `role`, if configured.
    pub fn role(&self, role: Role) -> Option<&RoleMap> {
        self.roles.iter().find(|m| m.role == role)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repo_stand_toml_maps_every_role() -> Result<()> {
        let stand = StandConfig::from_toml_str(include_str!("../../data/stand.toml"))?;
        assert_eq!(stand.roles.len(), Role::ALL.len());
        let phi = stand.role(Role::Phi).expect("phi configured");
        // deg -> rad: pi / 180 = 0.017453292519943295
        assert!((phi.to_column - 0.017_453_292_519_943_295).abs() < 1e-18);
        assert_eq!(Role::PAccumulator.column(), "p_accumulator_mpa");
        Ok(())
    }

    #[test]
    fn unknown_role_is_an_error_naming_the_key() {
        let text = "[stand]\nname = \"x\"\n[roles.p_tank]\nmessage = \"M\"\nsignal = \"S\"\nunit = \"MPa\"\nvalid = [0.0, 1.0]\n";
        let e = StandConfig::from_toml_str(text).expect_err("p_tank is not a role");
        assert!(e.to_string().contains("roles.p_tank"), "{e}");
    }

    #[test]
    fn inverted_range_and_bad_unit_are_rejected() {
        let base = "[stand]\nname = \"x\"\n[roles.phi]\nmessage = \"M\"\nsignal = \"S\"\n";
        let e = StandConfig::from_toml_str(&format!("{base}unit = \"deg\"\nvalid = [1.0, 0.0]\n"))
            .expect_err("min > max");
        assert!(e.to_string().contains("valid = [1, 0]"), "{e}");
        let e = StandConfig::from_toml_str(&format!("{base}unit = \"MPa\"\nvalid = [0.0, 1.0]\n"))
            .expect_err("MPa is no angle");
        assert!(e.to_string().contains("\"MPa\""), "{e}");
    }
}

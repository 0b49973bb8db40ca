//! `stand.toml`: which DBC signal (or which CANopen transmitter's object) feeds each trace
//! role, its unit and valid range, which messages follow J1939 conventions when the DBC
//! does not say so, and the CANopen nodes the recorder starts (`[canopen]`,
//! [`crate::canopen::config`]).

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::{Error, Result};

/// The stand's roles live with the trace schema they fill (`hydrobench_model::trace`).
pub use hydrobench_model::trace::Role;

/// Where one role comes from and what values are valid.
#[derive(Debug, Clone, PartialEq)]
pub struct RoleMap {
    /// The role.
    pub role: Role,
    /// DBC message name; empty for a CANopen role, whose signal is found in whichever
    /// message (TPDO) maps it.
    pub message: String,
    /// DBC signal name within the message (for a CANopen role the generated name,
    /// [`crate::canopen::pdo::signal_name`]).
    pub signal: String,
    /// The CANopen transmitter's (node, index, subindex) feeding the role, if it is one.
    pub canopen: Option<(u8, u16, u8)>,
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
    /// DBC messages that follow J1939 conventions although the DBC does not say so
    /// (`[j1939] messages = [...]`): their markers are read, and a 29-bit one matches by PGN.
    pub j1939: Vec<String>,
    /// stand.toml has a `[j1939]` section (an empty list included).
    pub j1939_section: bool,
    /// J1939 markers on every message, J1939 or not, as recorders before the `[j1939]`
    /// section read every DBC (PGN matching stays with the J1939 messages). stand.toml cannot
    /// set it: `hydrobench_store::reader::Recording::decoder` does, for the recordings of those
    /// recorders whose stand.toml has no `[j1939]` section.
    pub markers_everywhere: bool,
    /// The `[canopen]` section: the nodes the recorder starts and watches.
    pub canopen: Option<crate::canopen::config::Canopen>,
    /// The transducers' calibrations (`[calibration.<role>]`, see [`crate::calibration`]),
    /// in [`Role::ALL`] order; applied by the decoder after the DBC scaling.
    pub calibration: Vec<crate::calibration::Calibration>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStand {
    stand: RawInfo,
    #[serde(default)]
    roles: BTreeMap<String, RawRole>,
    j1939: Option<RawJ1939>,
    canopen: Option<crate::canopen::config::RawCanopen>,
    #[serde(default)]
    calibration: BTreeMap<String, crate::calibration::RawCalibration>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJ1939 {
    messages: Vec<String>,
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
    message: Option<String>,
    signal: Option<String>,
    node: Option<u32>,
    object: Option<u16>,
    subindex: Option<u8>,
    unit: String,
    valid: [f64; 2],
}

impl StandConfig {
    /// Parses and validates `stand.toml` text.
    pub fn from_toml_str(text: &str) -> Result<StandConfig> {
        let raw: RawStand = toml::from_str(text).map_err(|e| Error::Stand(e.to_string()))?;
        let canopen = raw.canopen.map(|c| c.validate()).transpose()?;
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
            let (message, signal, canopen_source) = match (r.message, r.signal, r.node, r.object) {
                (Some(m), Some(s), None, None) if r.subindex.is_none() => (m, s, None),
                (None, None, Some(node), Some(index)) => {
                    let sub = r.subindex.unwrap_or(0);
                    let node = u8::try_from(node)
                        .ok()
                        .filter(|n| crate::canopen::valid_node(u32::from(*n)))
                        .ok_or_else(|| {
                            Error::Stand(format!(
                                "[roles.{key}] node = {node}: a CANopen node id is 1 ..= 127"
                            ))
                        })?;
                    if canopen.as_ref().and_then(|c| c.node(node)).is_none() {
                        return Err(Error::Stand(format!(
                            "[roles.{key}] node = {node} is not listed under [[canopen.nodes]]"
                        )));
                    }
                    let name = crate::canopen::pdo::signal_name(node, index, sub);
                    (String::new(), name, Some((node, index, sub)))
                }
                _ => {
                    return Err(Error::Stand(format!(
                        "[roles.{key}]: expected either message and signal (a DBC signal) or node, object and subindex (a CANopen transmitter's object)"
                    )));
                }
            };
            roles.push(RoleMap {
                role,
                message,
                signal,
                canopen: canopen_source,
                unit: r.unit,
                to_column,
                valid: (lo, hi),
            });
        }
        roles.sort_by_key(|m| m.role.index());
        let mapped: Vec<Role> = roles.iter().map(|m| m.role).collect();
        let calibration = crate::calibration::parse(raw.calibration, &mapped)?;
        Ok(StandConfig {
            name: raw.stand.name,
            description: raw.stand.description,
            roles,
            j1939_section: raw.j1939.is_some(),
            j1939: raw.j1939.map(|j| j.messages).unwrap_or_default(),
            markers_everywhere: false,
            canopen,
            calibration,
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
        let stand = StandConfig::from_toml_str(include_str!("../../../data/stand.toml"))?;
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

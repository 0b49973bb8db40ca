//! The twin's parameter file: the effects of a real boom cylinder and its circuit that the
//! paper's equations (1)-(3) lack, one named entry each with its unit, physical range and
//! source (`data/twin/lv184a10-stand.toml`).
//!
//! ```toml
//! F_c0 = { value = 1500.0, unit = "N", min = 100.0, max = 8000.0, source = "..." }
//! ```
//!
//! `value` is in the SI unit (or degC) that `unit` must name exactly; `min`/`max` is the range
//! in which the effect is physically plausible (the value must lie inside; a condition such as
//! worn seals may take the twin outside it on purpose); `source` says where it comes from.
//! A missing, unknown or out-of-range key is refused with the key and the file named.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::{Error, Result};

/// The repository's twin parameters, embedded as the default stand twin.
pub const LV184A10_STAND_TOML: &str = include_str!("../../../../data/twin/lv184a10-stand.toml");

/// One entry of the file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TwinEntry {
    /// The value, in `unit`.
    pub value: f64,
    /// The unit the value is in (must be the one the key requires).
    pub unit: String,
    /// Lowest physically plausible value.
    pub min: f64,
    /// Highest physically plausible value.
    pub max: f64,
    /// Where the value comes from.
    pub source: String,
}

macro_rules! twin_params {
    ($( $field:ident, $key:literal, $unit:literal, $doc:literal; )*) => {
        /// The stand twin's own parameters (the plant geometry, masses, accumulator and
        /// valves come from the model's parameter file, the stand's design data).
        #[derive(Debug, Clone, PartialEq)]
        // The field docs carry units in brackets ("[N]"), not links.
        #[allow(rustdoc::broken_intra_doc_links)]
        pub struct TwinParams {
            $( #[doc = $doc] pub $field: f64, )*
            entries: BTreeMap<String, TwinEntry>,
        }

        /// (key, unit, meaning) of every twin parameter, in file order.
        pub const TWIN_SPECS: &[(&str, &str, &str)] = &[ $( ($key, $unit, $doc), )* ];

        impl TwinParams {
            fn zeroed() -> TwinParams {
                TwinParams { $( $field: 0.0, )* entries: BTreeMap::new() }
            }

            fn slot(&mut self, key: &str) -> Option<&mut f64> {
                match key {
                    $( $key => Some(&mut self.$field), )*
                    _ => None,
                }
            }

            /// The value of `key`, if it is a twin parameter.
            pub fn get(&self, key: &str) -> Option<f64> {
                match key {
                    $( $key => Some(self.$field), )*
                    _ => None,
                }
            }
        }
    };
}

twin_params! {
    f_c0, "F_c0", "N", "Coulomb friction of the boom cylinder's seals (piston and rod) at zero pressure [N].";
    f_cp, "f_cp", "m^2", "Growth of the Coulomb friction with the piston-side pressure: F_c = F_c0 + f_cp p [N/Pa = m^2].";
    stribeck_ratio, "stribeck_ratio", "1", "Breakaway (static) friction over Coulomb friction [1].";
    v_stribeck, "v_stribeck", "m/s", "Stribeck velocity: the breakaway excess decays as exp(-(v/v_s)^2) [m/s].";
    v_smooth, "v_smooth", "m/s", "Rod speed over which friction passes smoothly through zero, tanh(v/v_smooth) [m/s].";
    b_visc, "b_visc", "N s/m", "Viscous friction of the seals' oil film at t_ref [N s/m].";
    valve_wn, "valve_wn", "rad/s", "Natural frequency of the directional valve's spool [rad/s].";
    valve_zeta, "valve_zeta", "1", "Damping ratio of the spool [1].";
    valve_deadband, "valve_deadband", "1", "Spool overlap: the fraction of the spool stroke that opens nothing [1].";
    ramp_factor, "ramp_factor", "1", "Operator: mean valve ramp time over the scenario's ramp_s (a person on a lever is faster or slower than the test plan) [1].";
    ramp_sd, "ramp_sd", "1", "Operator: relative standard deviation of the valve ramp time from cycle to cycle [1].";
    opening_sd, "opening_sd", "1", "Operator: standard deviation of the valve opening (fraction of full stroke, below full) [1].";
    air_fraction, "air_fraction", "1", "Entrained free air in the line, volume fraction at atmospheric pressure [1].";
    air_kappa, "air_kappa", "1", "Polytropic index of the entrained air bubbles [1].";
    e_hose, "E_hose", "Pa", "Effective modulus of the hoses' and the chamber's expansion, referred to the line volume [Pa].";
    t_ambient, "t_ambient", "degC", "Ambient temperature the tank cools to [degC].";
    t_ref, "t_ref", "degC", "Temperature at which E_liq, a_y and b_visc hold [degC].";
    c_oil, "C_oil", "J/K", "Heat capacity of the oil in circulation (tank and lines) [J/K].";
    h_cool, "h_cool", "W/K", "Heat transfer from the tank and lines to ambient [W/K].";
    pump_efficiency, "pump_efficiency", "1", "Overall pump efficiency: the rest of the shaft power heats the oil [1].";
    e_temp_coef, "e_temp_coef", "1/K", "Relative fall of the oil's bulk modulus per kelvin [1/K].";
    visc_temp_coef, "visc_temp_coef", "1/K", "Viscosity-temperature coefficient: nu = nu_ref exp(-c (T - t_ref)) [1/K].";
    sensor_tau, "sensor_tau", "s", "Time constant of the pressure transducers' first-order lag [s].";
    pump_pistons, "pump_pistons", "1", "Number of pistons of the axial piston pump (ripple frequency z n) [1].";
    ripple_fraction, "ripple_fraction", "1", "Amplitude of the pump's pressure ripple at its outlet over the outlet pressure [1].";
}

impl TwinParams {
    /// The repository's stand twin ([`LV184A10_STAND_TOML`]).
    pub fn lv184a10_stand() -> Result<TwinParams> {
        TwinParams::from_toml_str(LV184A10_STAND_TOML, "data/twin/lv184a10-stand.toml")
    }

    /// Reads and validates a twin parameter file.
    pub fn load(path: &Path) -> Result<TwinParams> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::reading(path, e))?;
        TwinParams::from_toml_str(&text, &path.display().to_string())
    }

    /// Parses and validates a twin parameter document; `file` names it in the errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<TwinParams> {
        let bad = |reason: String| Error::Twin {
            file: file.to_owned(),
            reason,
        };
        let entries: BTreeMap<String, TwinEntry> =
            toml::from_str(text).map_err(|e| bad(e.to_string()))?;
        let known = || {
            TWIN_SPECS
                .iter()
                .map(|s| s.0)
                .collect::<Vec<_>>()
                .join(", ")
        };
        if let Some(key) = entries
            .keys()
            .find(|k| !TWIN_SPECS.iter().any(|s| s.0 == *k))
        {
            return Err(bad(format!("unknown key `{key}` (known: {})", known())));
        }
        let mut params = TwinParams::zeroed();
        for &(key, unit, meaning) in TWIN_SPECS {
            let entry = entries
                .get(key)
                .ok_or_else(|| bad(format!("missing key `{key}` [{unit}]: {meaning}")))?;
            if entry.unit != unit {
                return Err(bad(format!(
                    "`{key}` must be given in {unit}, found unit \"{}\"",
                    entry.unit
                )));
            }
            let v = entry.value;
            if !v.is_finite() || !entry.min.is_finite() || !entry.max.is_finite() {
                return Err(bad(format!(
                    "`{key}`: value and range must be finite numbers"
                )));
            }
            if entry.min > entry.max {
                return Err(bad(format!(
                    "`{key}`: min {} above max {}",
                    entry.min, entry.max
                )));
            }
            if v < entry.min || v > entry.max {
                return Err(bad(format!(
                    "`{key}` = {v} {unit} is outside its range [{}, {}]",
                    entry.min, entry.max
                )));
            }
            if unit != "degC" && v < 0.0 {
                return Err(bad(format!("`{key}` = {v} {unit} must not be negative")));
            }
            if let Some(slot) = params.slot(key) {
                *slot = v;
            }
        }
        let positive = [
            ("v_stribeck", params.v_stribeck),
            ("v_smooth", params.v_smooth),
            ("valve_wn", params.valve_wn),
            ("valve_zeta", params.valve_zeta),
            ("air_kappa", params.air_kappa),
            ("E_hose", params.e_hose),
            ("C_oil", params.c_oil),
            ("pump_efficiency", params.pump_efficiency),
            ("pump_pistons", params.pump_pistons),
            ("ramp_factor", params.ramp_factor),
        ];
        if let Some((key, v)) = positive.iter().find(|(_, v)| *v <= 0.0) {
            return Err(bad(format!("`{key}` = {v} must be positive")));
        }
        if params.valve_deadband >= 1.0 || params.pump_efficiency > 1.0 {
            return Err(bad(
                "`valve_deadband` must be below 1 and `pump_efficiency` at most 1".into(),
            ));
        }
        params.entries = entries;
        Ok(params)
    }

    /// The file entries by key (value, unit, range, source).
    pub fn entries(&self) -> &BTreeMap<String, TwinEntry> {
        &self.entries
    }

    /// Sets one value without range checks (a condition moves the twin out of its healthy
    /// range on purpose); unknown keys are refused.
    pub(crate) fn set_unchecked(&mut self, key: &str, value: f64) -> Result<()> {
        let slot = self.slot(key).ok_or_else(|| Error::Twin {
            file: "twin parameters".into(),
            reason: format!("unknown key `{key}`"),
        })?;
        *slot = value;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_twin_loads() {
        let t = TwinParams::lv184a10_stand().expect("shipped twin");
        assert_eq!(t.entries().len(), TWIN_SPECS.len());
        assert!(t.sensor_tau > 0.0 && t.sensor_tau < 0.01);
    }

    #[test]
    fn missing_unknown_and_out_of_range_keys_name_the_key_and_the_file() {
        let text = LV184A10_STAND_TOML;
        let missing: String = text
            .lines()
            .filter(|l| !l.starts_with("sensor_tau "))
            .collect::<Vec<_>>()
            .join("\n");
        let e = TwinParams::from_toml_str(&missing, "my-twin.toml").expect_err("refused");
        let m = e.to_string();
        assert!(
            m.contains("my-twin.toml") && m.contains("missing key `sensor_tau`"),
            "{m}"
        );

        let unknown = format!(
            "{text}\nF_cx = {{ value = 1.0, unit = \"N\", min = 0.0, max = 2.0, source = \"\" }}\n"
        );
        let m = TwinParams::from_toml_str(&unknown, "my-twin.toml")
            .expect_err("refused")
            .to_string();
        assert!(
            m.contains("my-twin.toml") && m.contains("unknown key `F_cx`"),
            "{m}"
        );
        assert!(m.contains("known: F_c0"), "{m}");

        let out: String = text
            .lines()
            .map(|l| {
                if l.starts_with("sensor_tau ") {
                    "sensor_tau = { value = 0.5, unit = \"s\", min = 0.0001, max = 0.005, source = \"\" }"
                        .to_string()
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n");
        let m = TwinParams::from_toml_str(&out, "my-twin.toml")
            .expect_err("refused")
            .to_string();
        assert!(
            m.contains("my-twin.toml") && m.contains("`sensor_tau` = 0.5 s is outside its range"),
            "{m}"
        );

        let unit = text.replace("unit = \"N s/m\"", "unit = \"kN s/m\"");
        let m = TwinParams::from_toml_str(&unit, "t.toml")
            .expect_err("refused")
            .to_string();
        assert!(m.contains("`b_visc` must be given in N s/m"), "{m}");
    }
}

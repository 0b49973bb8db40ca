//! Model parameters: every symbol of the paper's parameter list plus what a full bench cycle
//! needs, loaded from TOML and validated.
//!
//! File format (see `data/params/lv184a10.toml`): one inline table per key,
//!
//! ```toml
//! d_c = { value = 0.12, unit = "m", min = 0.10, max = 0.125, calibrated = false, source = "..." }
//! ```
//!
//! `value` is in the SI unit that `unit` must name exactly (the loader rejects any other
//! spelling, so a value in mm or MPa cannot slip through); `min`/`max` are the bounds a fit
//! may move the value in (the value must lie inside them); `calibrated = true` marks values
//! chosen so that the default scenarios reproduce the paper's headline results, `false` marks
//! values taken from public data or the paper; `source` says where the value comes from.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result, parse_toml, read_text};

/// The default parameter file of the LV-184A-10 boom (copied into the binary).
pub const LV184A10_TOML: &str = include_str!("../../data/params/lv184a10.toml");

/// What a parameter's value must satisfy besides its bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Check {
    /// Strictly positive (lengths, volumes, moduli, masses).
    Positive,
    /// Zero or positive (leakage, friction).
    NonNegative,
    /// An angle in [-pi, pi].
    Angle,
    /// In (0, 1] (flow coefficient).
    Fraction,
    /// Above 1 (polytropic exponent).
    AboveOne,
}

/// One entry of a parameter file, as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamEntry {
    /// Value in the SI unit named by `unit`.
    pub value: f64,
    /// The unit, spelled exactly as the model expects (e.g. `"m^3"`, `"Pa"`).
    pub unit: String,
    /// Lower bound for a fit.
    pub min: f64,
    /// Upper bound for a fit.
    pub max: f64,
    /// True when the value was calibrated to reproduce the paper's headline results.
    pub calibrated: bool,
    /// Where the value comes from.
    pub source: String,
}

macro_rules! params {
    ($( $field:ident, $key:literal, $unit:literal, $check:ident, $doc:literal; )*) => {
        /// The model's parameters in SI units (field docs give the paper's symbol).
        ///
        /// Build with [`Params::lv184a10`], [`Params::load`] or [`Params::from_toml_str`];
        /// change with [`Params::set`] so that every value stays validated.
        #[derive(Debug, Clone, PartialEq)]
        // The field docs are the meanings the parameter file shows too, with units in brackets
        // ("[m]"), not links.
        #[allow(rustdoc::broken_intra_doc_links)]
        pub struct Params {
            $( #[doc = $doc] pub $field: f64, )*
            entries: BTreeMap<String, ParamEntry>,
        }

        /// (key, unit, check, meaning) of every parameter, in file order.
        const SPECS: &[(&str, &str, Check, &str)] = &[ $( ($key, $unit, Check::$check, $doc), )* ];

        impl Params {
            fn zeroed() -> Params {
                Params { $( $field: 0.0, )* entries: BTreeMap::new() }
            }

            fn slot(&mut self, key: &str) -> Option<&mut f64> {
                match key {
                    $( $key => Some(&mut self.$field), )*
                    _ => None,
                }
            }

            /// The value of the parameter called `key` (the file's key, e.g. `"V0"`).
            pub fn get(&self, key: &str) -> Option<f64> {
                match key {
                    $( $key => Some(self.$field), )*
                    _ => None,
                }
            }
        }
    };
}

params! {
    j_logs, "J_logs", "kg m^2", Positive, "J_бр: moment of inertia of the log bundle about the boom pivot O1 [kg m^2].";
    j_stick, "J_stick", "kg m^2", Positive, "J_p: moment of inertia of the stick about O1 [kg m^2].";
    j_boom, "J_boom", "kg m^2", Positive, "J_c: moment of inertia of the boom about O1 [kg m^2].";
    g_logs, "G_logs", "N", Positive, "G_бр: weight of the log bundle in the grab [N].";
    g_stick, "G_stick", "N", Positive, "G_p: weight of the stick [N].";
    g_boom, "G_boom", "N", Positive, "G_c: weight of the boom [N].";
    l_load, "L", "m", Positive, "L: horizontal reach of the load from O1 at phi = alpha [m].";
    l_stick, "l_stick", "m", Positive, "l_у,р: arm of the stick's weight about O1 [m].";
    l_boom, "l_boom", "m", Positive, "l_у,с: arm of the boom's weight about O1 [m].";
    l, "l", "m", Positive, "l = |O1C|: pivot to the cylinder's rod eye on the boom (eq. 3) [m].";
    b1, "b1", "m", Positive, "b1 = |O1D|: pivot to the cylinder's base eye on the column (eq. 3) [m].";
    gamma, "gamma", "rad", Angle, "gamma: angle D-O1-C at phi = 0 (eq. 3) [rad].";
    alpha, "alpha", "rad", Angle, "alpha: slope angle (eq. 1) [rad].";
    s_min, "s_min", "m", Positive, "Boom cylinder length (eye to eye) fully retracted [m].";
    s_max, "s_max", "m", Positive, "Boom cylinder length fully extended [m].";
    d_c, "d_c", "m", Positive, "d_c: bore of the boom cylinder [m].";
    d_p, "d_p", "m", Positive, "d_p: bore of the recuperation cylinder (mounted beside the boom cylinder, same eyes) [m].";
    q_n, "q_n", "m^3/rev", Positive, "q_н: pump displacement [m^3/rev].";
    n_n, "n_n", "rev/s", Positive, "n_н: pump speed [rev/s].";
    mu, "mu", "1", Fraction, "mu: flow coefficient of the accumulator throttle (eq. 2).";
    d_ak, "d_ak", "m", Positive, "d_ак: bore of the accumulator throttle (damper 22) (eq. 2) [m].";
    rho, "rho", "kg/m^3", Positive, "rho: oil density (eq. 2) [kg/m^3].";
    p_cr, "p_cr", "Pa", Positive, "Laminar/turbulent transition of the regularised throttle law (not in the paper) [Pa].";
    a_y, "a_y", "m^3/(s Pa)", NonNegative, "a_y: leakage coefficient of the piston-side line [m^3/(s Pa)].";
    v_sum, "V_sum", "m^3", Positive, "V_сум: oil volume of the pressure line and piston chamber [m^3].";
    e_red, "E_red", "Pa", Positive, "E_пр: reduced bulk modulus of oil, hoses and cylinder [Pa].";
    e_liq, "E_liq", "Pa", Positive, "E_ж: bulk modulus of the oil (accumulator, eq. 1) [Pa].";
    v0, "V0", "m^3", Positive, "V0: accumulator volume (gas volume at precharge) [m^3].";
    p0, "P0", "Pa", Positive, "P0: accumulator precharge pressure [Pa].";
    k, "K", "1", AboveOne, "K: polytropic exponent of the accumulator gas (paper: 1.41).";
    g, "g", "m/s^2", Positive, "g: gravitational acceleration (converts scenario load masses to weights) [m/s^2].";
    p_relief, "p_relief", "Pa", Positive, "Setting of the relief valve 19 [Pa].";
    k_relief, "k_relief", "m^3/(s Pa)", Positive, "Flow gain of the relief valve above its setting [m^3/(s Pa)].";
    relief_band, "relief_band", "Pa", Positive, "Pressure band over which the relief valve opens smoothly [Pa].";
    k_valve, "k_valve", "m^3/(s Pa^0.5)", Positive, "Orifice coefficient of the directional valve, piston side to tank, full lowering [m^3/(s Pa^0.5)].";
    p_return, "p_return", "Pa", NonNegative, "Back pressure of the return line (rod side and tank) [Pa].";
    p_standby, "p_standby", "Pa", NonNegative, "Pump outlet pressure while the valve is centred (open-centre circulation) [Pa].";
    c_visc, "c_visc", "N m s/rad", NonNegative, "Viscous friction of the pivot and cylinder seals, about O1 [N m s/rad].";
    omega_check, "omega_check", "rad/s", Positive, "Boom speed over which the recuperation delivery check valve opens fully (regularisation) [rad/s].";
}

impl Params {
    /// The default LV-184A-10 parameters ([`LV184A10_TOML`]).
    pub fn lv184a10() -> Result<Params> {
        Params::from_toml_str(LV184A10_TOML)
    }

    /// Reads and validates a parameter file. Its errors do not name the file: the caller does.
    pub fn load(path: &Path) -> Result<Params> {
        Params::from_toml_str(&read_text(path)?)
    }

    /// Parses and validates a parameter document: every key present, in its unit, inside its
    /// bounds and physical; unknown keys are errors.
    pub fn from_toml_str(text: &str) -> Result<Params> {
        let entries: BTreeMap<String, ParamEntry> = parse_toml("parameters", text)?;
        let mut params = Params::zeroed();
        for key in entries.keys() {
            if !SPECS.iter().any(|(k, ..)| k == key) {
                return Err(Error::UnknownKey {
                    key: key.clone(),
                    known: SPECS.iter().map(|s| s.0).collect::<Vec<_>>().join(", "),
                });
            }
        }
        for &(key, unit, check, meaning) in SPECS {
            let entry = entries
                .get(key)
                .ok_or(Error::MissingKey { key, unit, meaning })?;
            if entry.unit != unit {
                return Err(Error::WrongUnit {
                    key: key.to_owned(),
                    expected: unit,
                    found: entry.unit.clone(),
                });
            }
            if entry.min.partial_cmp(&entry.max) != Some(std::cmp::Ordering::Less)
                && entry.min != entry.max
            {
                return Err(bad(key, entry.min, format!("min above max {}", entry.max)));
            }
            check_value(key, entry.value, check)?;
            check_bounds(key, entry.value, entry)?;
            if let Some(slot) = params.slot(key) {
                *slot = entry.value;
            }
        }
        params.entries = entries;
        params.check_relations()?;
        Ok(params)
    }

    /// Sets one parameter, validating it like the loader (check and bounds) and the
    /// relations between parameters. On error the parameters are unchanged.
    pub fn set(&mut self, key: &str, value: f64) -> Result<()> {
        let (_, _, check, _) =
            SPECS
                .iter()
                .find(|(k, ..)| *k == key)
                .copied()
                .ok_or_else(|| Error::UnknownKey {
                    key: key.to_owned(),
                    known: SPECS.iter().map(|s| s.0).collect::<Vec<_>>().join(", "),
                })?;
        check_value(key, value, check)?;
        if let Some(entry) = self.entries.get(key) {
            check_bounds(key, value, entry)?;
        }
        let mut next = self.clone();
        if let Some(slot) = next.slot(key) {
            *slot = value;
        }
        if let Some(entry) = next.entries.get_mut(key) {
            entry.value = value;
        }
        next.check_relations()?;
        *self = next;
        Ok(())
    }

    /// The file entries (value, unit, bounds, calibrated, source) by key, for a fit or a
    /// report.
    pub fn entries(&self) -> &BTreeMap<String, ParamEntry> {
        &self.entries
    }

    /// Widens the bounds of `key` so that they hold `value` (a plant set outside its design
    /// range on purpose, e.g. a stand twin with a fault). Errors on an unknown key.
    pub fn widen_bounds(&mut self, key: &str, value: f64) -> Result<()> {
        let entry = self.entries.get_mut(key).ok_or_else(|| Error::UnknownKey {
            key: key.to_owned(),
            known: SPECS.iter().map(|s| s.0).collect::<Vec<_>>().join(", "),
        })?;
        entry.min = entry.min.min(value);
        entry.max = entry.max.max(value);
        Ok(())
    }

    /// Narrows the bounds of `key` to their intersection with [`min`, `max`] (a fit that
    /// knows more than the file, e.g. a precharge below the lowest accumulator pressure
    /// recorded), moving its value inside them. Errors on an unknown key or an empty range.
    pub fn narrow_bounds(&mut self, key: &str, min: f64, max: f64) -> Result<()> {
        let entry = self.entries.get(key).ok_or_else(|| Error::UnknownKey {
            key: key.to_owned(),
            known: SPECS.iter().map(|s| s.0).collect::<Vec<_>>().join(", "),
        })?;
        let (lo, hi) = (entry.min.max(min), entry.max.min(max));
        if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
            return Err(bad(
                key,
                entry.value,
                format!(
                    "bounds [{}, {}] and [{min}, {max}] do not overlap",
                    entry.min, entry.max
                ),
            ));
        }
        let value = entry.value.clamp(lo, hi);
        if let Some(entry) = self.entries.get_mut(key) {
            (entry.min, entry.max) = (lo, hi);
        }
        self.set(key, value)
    }

    /// Marks `key` as calibrated and replaces its `source` (a fit records where its value
    /// came from). Errors on an unknown key.
    pub fn annotate(&mut self, key: &str, source: String) -> Result<()> {
        let entry = self.entries.get_mut(key).ok_or_else(|| Error::UnknownKey {
            key: key.to_owned(),
            known: SPECS.iter().map(|s| s.0).collect::<Vec<_>>().join(", "),
        })?;
        entry.calibrated = true;
        entry.source = source;
        Ok(())
    }

    /// The parameters as a parameter file ([`Params::load`] reads it back unchanged), one
    /// inline table per key in the order of the built-in file, after `header` (each line
    /// written as a `#` comment).
    pub fn to_toml_string(&self, header: &str) -> String {
        let mut out = String::new();
        for line in header.lines() {
            out.push_str("# ");
            out.push_str(line);
            out.push('\n');
        }
        let float = |v: f64| toml::Value::Float(v).to_string();
        for (key, ..) in SPECS {
            let Some(e) = self.entries.get(*key) else {
                continue;
            };
            out.push_str(&format!(
                "{key} = {{ value = {}, unit = {}, min = {}, max = {}, calibrated = {}, source = {} }}\n",
                float(self.get(key).unwrap_or(e.value)),
                toml::Value::String(e.unit.clone()),
                float(e.min),
                float(e.max),
                e.calibrated,
                toml::Value::String(e.source.clone()),
            ));
        }
        out
    }

    /// The keys of the parameters marked `calibrated = true`.
    pub fn calibrated_keys(&self) -> Vec<&str> {
        self.entries
            .iter()
            .filter(|(_, e)| e.calibrated)
            .map(|(k, _)| k.as_str())
            .collect()
    }

    fn check_relations(&self) -> Result<()> {
        if self.p0 >= self.p_relief {
            return Err(bad(
                "P0",
                self.p0,
                format!(
                    "precharge must be below the relief setting p_relief = {} Pa",
                    self.p_relief
                ),
            ));
        }
        if self.s_min >= self.s_max {
            return Err(bad(
                "s_min",
                self.s_min,
                format!("must be below s_max = {} m", self.s_max),
            ));
        }
        if self.p_return >= self.p0 {
            return Err(bad(
                "p_return",
                self.p_return,
                format!(
                    "return back pressure must be below the precharge P0 = {} Pa",
                    self.p0
                ),
            ));
        }
        if self.p_standby >= self.p_relief {
            return Err(bad(
                "p_standby",
                self.p_standby,
                format!("must be below p_relief = {} Pa", self.p_relief),
            ));
        }
        Ok(())
    }
}

fn bad(key: &str, value: f64, reason: String) -> Error {
    Error::BadValue {
        key: key.to_owned(),
        value,
        reason,
    }
}

fn check_value(key: &str, value: f64, check: Check) -> Result<()> {
    if !value.is_finite() {
        return Err(bad(key, value, "not a finite number".into()));
    }
    let reason = match check {
        Check::Positive if value <= 0.0 => Some("must be positive (non-physical otherwise)"),
        Check::NonNegative if value < 0.0 => Some("must not be negative"),
        Check::Angle if value.abs() > std::f64::consts::PI => {
            Some("an angle must lie in [-pi, pi] rad")
        }
        Check::Fraction if value <= 0.0 || value > 1.0 => Some("a flow coefficient lies in (0, 1]"),
        Check::AboveOne if value <= 1.0 => Some("a polytropic exponent is above 1"),
        _ => None,
    };
    match reason {
        Some(r) => Err(bad(key, value, r.into())),
        None => Ok(()),
    }
}

fn check_bounds(key: &str, value: f64, entry: &ParamEntry) -> Result<()> {
    if value < entry.min || value > entry.max {
        return Err(bad(
            key,
            value,
            format!("outside its bounds [{}, {}]", entry.min, entry.max),
        ));
    }
    Ok(())
}

/// The keys, units and meanings of all parameters, in file order.
pub fn parameter_specs() -> impl Iterator<Item = (&'static str, &'static str, &'static str)> {
    SPECS.iter().map(|&(k, u, _, m)| (k, u, m))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn syntax_error_carries_the_parsers_error_as_its_source() {
        let err = Params::from_toml_str("V0 = {").expect_err("not TOML");
        assert_eq!(err.to_string(), "parameters");
        let source = std::error::Error::source(&err).expect("the parser's error");
        assert!(source.to_string().contains("line 1"), "{source}");
    }

    fn replace_entry(key: &str, new_line: &str) -> String {
        LV184A10_TOML
            .lines()
            .map(|line| {
                if line.starts_with(&format!("{key} =")) {
                    new_line.to_owned()
                } else {
                    line.to_owned()
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn default_file_loads_with_every_key() {
        let p = Params::lv184a10().expect("default parameters are valid");
        assert_eq!(p.entries().len(), SPECS.len());
        assert_eq!(p.get("K"), Some(1.41), "the paper gives K = 1.41");
        assert!(!p.calibrated_keys().is_empty());
    }

    #[test]
    fn written_file_reads_back_with_a_changed_value() {
        let mut p = Params::lv184a10().expect("default");
        p.set("E_red", 1.234_567_890_123e9).expect("inside bounds");
        p.annotate("E_red", "fitted \"here\"".into())
            .expect("known key");
        let text = p.to_toml_string("fitted parameters\nsecond line");
        assert!(
            text.starts_with("# fitted parameters\n# second line\n"),
            "{text}"
        );
        let back = Params::from_toml_str(&text).expect("reads back");
        assert_eq!(back, p, "every value, bound, flag and source survives");
        assert_eq!(back.get("E_red"), Some(1.234_567_890_123e9));
        assert_eq!(back.entries()["E_red"].source, "fitted \"here\"");
    }

    #[test]
    fn missing_key_is_named() {
        let text = replace_entry("V0", "");
        let err = Params::from_toml_str(&text).expect_err("V0 removed");
        assert!(matches!(err, Error::MissingKey { key: "V0", .. }), "{err}");
        assert!(err.to_string().contains("\"V0\""), "{err}");
    }

    #[test]
    fn wrong_unit_is_named() {
        let text = replace_entry(
            "V0",
            r#"V0 = { value = 10.0, unit = "L", min = 2.0, max = 20.0, calibrated = true, source = "t" }"#,
        );
        let err = Params::from_toml_str(&text).expect_err("unit L");
        assert!(
            err.to_string()
                .contains("\"V0\" has unit \"L\", expected \"m^3\""),
            "{err}"
        );
    }

    #[test]
    fn negative_volume_is_rejected() {
        let text = replace_entry(
            "V_sum",
            r#"V_sum = { value = -0.008, unit = "m^3", min = -1.0, max = 1.0, calibrated = true, source = "t" }"#,
        );
        let err = Params::from_toml_str(&text).expect_err("negative volume");
        assert!(
            err.to_string()
                .contains("\"V_sum\" = -0.008: must be positive"),
            "{err}"
        );
    }

    #[test]
    fn precharge_above_relief_is_rejected() {
        let text = replace_entry(
            "P0",
            r#"P0 = { value = 3.0e7, unit = "Pa", min = 1.0e6, max = 4.0e7, calibrated = true, source = "t" }"#,
        );
        let err = Params::from_toml_str(&text).expect_err("P0 above relief");
        assert!(err.to_string().contains("\"P0\""), "{err}");
        assert!(err.to_string().contains("relief"), "{err}");
    }

    #[test]
    fn value_outside_bounds_and_unknown_key_are_rejected() {
        let mut p = Params::lv184a10().expect("default");
        let err = p.set("d_ak", 1.0).expect_err("1 m throttle");
        assert!(err.to_string().contains("outside its bounds"), "{err}");
        assert!(p.set("d_akk", 0.004).is_err());
        let text = format!(
            "{LV184A10_TOML}\nextra = {{ value = 1.0, unit = \"m\", min = 0.0, max = 2.0, calibrated = false, source = \"t\" }}\n"
        );
        let err = Params::from_toml_str(&text).expect_err("unknown key");
        assert!(
            err.to_string().contains("unknown parameter \"extra\""),
            "{err}"
        );
    }
}

//! The pressure unit a lab reads (`--units bar|MPa|psi`): one conversion from the MPa every
//! computation uses, and the unit's symbol from the label tables. Presentation only: the
//! analysis, the model and the JSON outputs stay in MPa (their keys say `_mpa`).
//!
//! 1 MPa = 10 bar exactly (1 bar = 1e5 Pa); 1 psi = 6894.757293168 Pa exactly (one pound-force,
//! 0.45359237 kg x 9.80665 m/s^2, on one square inch, 0.0254^2 m^2).

use std::str::FromStr;

use crate::{Lang, labels};

/// Pascals in one psi: 0.45359237 * 9.80665 / 0.0254^2.
pub const PSI_PA: f64 = 6894.757293168;

/// A unit to present pressures in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PressureUnit {
    /// Megapascal (the computation's unit).
    #[default]
    MPa,
    /// Bar (1e5 Pa).
    Bar,
    /// Pound-force per square inch.
    Psi,
}

impl PressureUnit {
    /// How many of this unit make one MPa.
    pub fn per_mpa(self) -> f64 {
        match self {
            PressureUnit::MPa => 1.0,
            PressureUnit::Bar => 10.0,
            PressureUnit::Psi => 1e6 / PSI_PA,
        }
    }

    /// `mpa` in this unit.
    pub fn from_mpa(self, mpa: f64) -> f64 {
        mpa * self.per_mpa()
    }

    /// A quantity in MPa^`power` in this unit (a variance has power 2, a kurtosis 0).
    pub fn scale(self, value: f64, power: i32) -> f64 {
        value * self.per_mpa().powi(power)
    }

    /// The unit's symbol in `lang` (`MPa`/`МПа`, `bar`/`бар`, `psi`).
    pub fn symbol(self, lang: Lang) -> &'static str {
        let l = labels(lang);
        match self {
            PressureUnit::MPa => l.mpa,
            PressureUnit::Bar => l.bar,
            PressureUnit::Psi => l.psi,
        }
    }

    /// The suffix of a column name in this unit (`mpa`, `bar`, `psi`).
    pub fn suffix(self) -> &'static str {
        match self {
            PressureUnit::MPa => "mpa",
            PressureUnit::Bar => "bar",
            PressureUnit::Psi => "psi",
        }
    }

    /// `text` (a label written in MPa) with this unit's symbol instead (`Mean, MPa` ->
    /// `Mean, bar`; a column name's `_mpa` -> `_bar`).
    pub fn relabel(self, text: &str, lang: Lang) -> String {
        text.replace(labels(lang).mpa, self.symbol(lang))
            .replace("_mpa", &format!("_{}", self.suffix()))
    }
}

impl FromStr for PressureUnit {
    type Err = String;

    /// `MPa`, `bar` or `psi` (any case).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "mpa" => Ok(PressureUnit::MPa),
            "bar" => Ok(PressureUnit::Bar),
            "psi" => Ok(PressureUnit::Psi),
            _ => Err(format!("unit {s:?}: expected bar, MPa or psi")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_by_hand() {
        // 14.94 MPa = 149.4 bar
        assert!((PressureUnit::Bar.from_mpa(14.94) - 149.4).abs() < 1e-12);
        // 1 MPa = 1e6 / 6894.757293168 psi = 145.0377377302092 psi
        assert!((PressureUnit::Psi.from_mpa(1.0) - 145.037_737_730_209_2).abs() < 1e-9);
        // 0.45359237 kg * 9.80665 m/s^2 / (0.0254 m)^2 = 6894.757293168361 Pa
        assert!((0.453_592_37 * 9.806_65 / (0.0254 * 0.0254) - PSI_PA).abs() < 1e-6);
        assert_eq!(PressureUnit::MPa.from_mpa(14.94), 14.94);
        assert_eq!("BAR".parse::<PressureUnit>(), Ok(PressureUnit::Bar));
        assert!("kPa".parse::<PressureUnit>().is_err());
    }

    #[test]
    fn labels_follow_the_unit() {
        assert_eq!(
            PressureUnit::Bar.relabel("Mean, MPa", Lang::En),
            "Mean, bar"
        );
        assert_eq!(PressureUnit::Psi.relabel("peak_mpa", Lang::En), "peak_psi");
        assert_eq!(
            PressureUnit::Bar.relabel("Среднее, МПа", Lang::Ru),
            "Среднее, бар"
        );
    }
}

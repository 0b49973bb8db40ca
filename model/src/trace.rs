//! The one trace schema shared by recorded and simulated runs.
//!
//! A trace is a table of columns sampled on one time base. Recorded runs (decoded
//! from MCAP by the analyse crate) and simulated runs (this crate) use the same
//! column names and units, so every statistic, figure and model-vs-experiment
//! comparison works on both. Column names are the stand's *roles* ([`Role`], the
//! `[roles.*]` tables of `data/stand.toml`) with a unit suffix; the suffix is the unit of
//! the stored values (engineering units at this edge: MPa, not Pa).

/// Time since the start of the run \[s\].
pub const T_S: &str = "t_s";
/// Boom angle phi \[rad\] (paper: φ).
pub const PHI_RAD: &str = "phi_rad";
/// Pressure in the boom cylinder's piston-side line p \[MPa\] (paper: p).
pub const P_PISTON_MPA: &str = "p_piston_mpa";
/// Pressure on the boom cylinder's rod side \[MPa\].
pub const P_ROD_MPA: &str = "p_rod_mpa";
/// Accumulator pressure P_A \[MPa\] (paper: P_A).
pub const P_ACCUMULATOR_MPA: &str = "p_accumulator_mpa";
/// Pump outlet pressure \[MPa\].
pub const P_PUMP_MPA: &str = "p_pump_mpa";
/// Directional valve command [%], +100 = full lift, -100 = full lower, 0 = closed.
pub const VALVE_PCT: &str = "valve_pct";
/// Oil temperature [°C].
pub const T_OIL_C: &str = "t_oil_c";

/// A measured quantity of the stand: a `[roles.<key>]` table of `data/stand.toml` names the
/// DBC signal that feeds it, and every recorded trace column is a role with a unit suffix.
///
/// The one list of roles: the trace column ([`Role::column`]) and its unit
/// ([`Role::column_unit`]), the `stand.toml` key ([`Role::key`]) and the position in
/// [`Role::ALL`] ([`Role::index`], the slot a loader keeps a role's samples in) all come from
/// here.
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
    /// The number of roles.
    pub const COUNT: usize = 7;

    /// Every role, in the trace's display order (the order of [`ROLE_COLUMNS`]).
    pub const ALL: [Role; Role::COUNT] = [
        Role::Phi,
        Role::PPiston,
        Role::PRod,
        Role::PAccumulator,
        Role::PPump,
        Role::Valve,
        Role::TOil,
    ];

    /// The position of this role in [`Role::ALL`] (and of its column in [`ROLE_COLUMNS`]).
    pub const fn index(self) -> usize {
        ROLE_INDEX[self as usize]
    }

    /// The key in `stand.toml` (`p_piston`, `phi`, ...).
    pub const fn key(self) -> &'static str {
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

    /// The trace column this role fills.
    pub const fn column(self) -> &'static str {
        match self {
            Role::PPiston => P_PISTON_MPA,
            Role::PRod => P_ROD_MPA,
            Role::PAccumulator => P_ACCUMULATOR_MPA,
            Role::PPump => P_PUMP_MPA,
            Role::Phi => PHI_RAD,
            Role::Valve => VALVE_PCT,
            Role::TOil => T_OIL_C,
        }
    }

    /// The unit of the column's values (its name's suffix): `MPa`, `rad`, `%` or `degC`.
    pub const fn column_unit(self) -> &'static str {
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

    /// Factor from a signal's unit (as a DBC declares it: `bar`, `deg`, ...) to this role's
    /// column unit, if the pair is known.
    pub fn factor_from(self, signal_unit: &str) -> Option<f64> {
        match (self.column_unit(), signal_unit) {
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

/// [`Role::index`] by discriminant, derived from [`Role::ALL`]; compiling it checks that
/// `ALL` holds every role once.
const ROLE_INDEX: [usize; Role::COUNT] = {
    let mut index = [usize::MAX; Role::COUNT];
    let mut i = 0;
    while i < Role::COUNT {
        let d = Role::ALL[i] as usize;
        assert!(index[d] == usize::MAX, "a role twice in Role::ALL");
        index[d] = i;
        i += 1;
    }
    index
};

/// The columns every recorded trace can have (one per stand role), in display order: the
/// [`Role::column`] of each of [`Role::ALL`].
pub const ROLE_COLUMNS: [&str; Role::COUNT] = {
    let mut columns = [""; Role::COUNT];
    let mut i = 0;
    while i < Role::COUNT {
        columns[i] = Role::ALL[i].column();
        i += 1;
    }
    columns
};

/// A table of equally long `f64` columns; the first column is always [`T_S`].
///
/// Used for simulated runs, and by the analyse crate as the plain-Rust form of a
/// recorded run, so both sides of a model-vs-experiment comparison have one type.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    columns: Vec<(String, Vec<f64>)>,
}

impl Trace {
    /// A trace with only the time column.
    pub fn new(t_s: Vec<f64>) -> Self {
        Trace {
            columns: vec![(T_S.to_owned(), t_s)],
        }
    }

    /// Adds (or replaces) a column. Its length must equal the time column's.
    ///
    /// # Panics
    /// When the length differs: that is a bug in the code building the trace, not bad input.
    pub fn set_column(&mut self, name: &str, values: Vec<f64>) {
        assert_eq!(
            values.len(),
            self.len(),
            "column {name} has {} values, the time column {}",
            values.len(),
            self.len()
        );
        match self.columns.iter_mut().find(|(n, _)| n == name) {
            Some((_, v)) => *v = values,
            None => self.columns.push((name.to_owned(), values)),
        }
    }

    /// The column called `name`, if present.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }

    /// The time column \[s\].
    pub fn t_s(&self) -> &[f64] {
        self.columns
            .first()
            .map(|(_, v)| v.as_slice())
            .unwrap_or(&[])
    }

    /// All columns in order, time first.
    pub fn columns(&self) -> impl Iterator<Item = (&str, &[f64])> {
        self.columns.iter().map(|(n, v)| (n.as_str(), v.as_slice()))
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, |(_, v)| v.len())
    }

    /// True when the trace has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Boom speed phi' [rad/s] (model only).
pub const OMEGA_RAD_S: &str = "omega_rad_s";
/// Pump flow into the piston-side line [L/min] (model only).
pub const Q_PUMP_LPM: &str = "q_pump_lpm";
/// Flow from the accumulator through the damper into the line [L/min], negative while the
/// line charges it (model only).
pub const Q_ACC_LPM: &str = "q_acc_lpm";
/// Flow swept by the boom cylinder A r phi' [L/min] (model only).
pub const Q_CYL_LPM: &str = "q_cyl_lpm";
/// Flow from the recuperation cylinder into the accumulator [L/min] (model only).
pub const Q_RECUP_LPM: &str = "q_recup_lpm";
/// Flow through the relief valve [L/min] (model only).
pub const Q_RELIEF_LPM: &str = "q_relief_lpm";
/// sin(beta) of eq. (3) at the current angle (model only; the paper's Fig. 3).
pub const SIN_BETA: &str = "sin_beta";
/// Bench cycle number, 1-based (model only).
pub const CYCLE: &str = "cycle";
/// Cumulative pump energy into the line \[kJ\] (model only).
pub const E_PUMP_KJ: &str = "e_pump_kj";
/// Cumulative accumulator energy delivered into the line \[kJ\] (model only).
pub const E_ACC_KJ: &str = "e_acc_kj";
/// Cumulative hydraulic energy delivered to the boom cylinder \[kJ\] (model only).
pub const E_CYL_KJ: &str = "e_cyl_kj";
/// Cumulative throttle (damper) loss \[kJ\] (model only).
pub const E_THROTTLE_KJ: &str = "e_throttle_kj";
/// Cumulative energy pumped into the accumulator by the recuperation cylinder \[kJ\].
pub const E_RECUP_KJ: &str = "e_recup_kj";
/// Potential energy of boom and load relative to phi = alpha \[kJ\] (model only).
pub const E_POTENTIAL_KJ: &str = "e_potential_kj";
/// Energy stored in the accumulator relative to empty (P0) \[kJ\] (model only).
pub const E_ACC_STORED_KJ: &str = "e_acc_stored_kj";

/// The columns only a simulated trace has, in the order of [`MODEL_COLUMNS`].
const MODEL_ONLY_COLUMNS: [&str; 15] = [
    OMEGA_RAD_S,
    Q_PUMP_LPM,
    Q_ACC_LPM,
    Q_CYL_LPM,
    Q_RECUP_LPM,
    Q_RELIEF_LPM,
    SIN_BETA,
    CYCLE,
    E_PUMP_KJ,
    E_ACC_KJ,
    E_CYL_KJ,
    E_THROTTLE_KJ,
    E_RECUP_KJ,
    E_POTENTIAL_KJ,
    E_ACC_STORED_KJ,
];

/// The columns of a simulated trace, in order: time, the stand's roles ([`ROLE_COLUMNS`]),
/// then model-only columns.
pub const MODEL_COLUMNS: [&str; 1 + Role::COUNT + MODEL_ONLY_COLUMNS.len()] = {
    let mut columns = [T_S; 1 + Role::COUNT + MODEL_ONLY_COLUMNS.len()];
    let mut i = 0;
    while i < Role::COUNT {
        columns[1 + i] = ROLE_COLUMNS[i];
        i += 1;
    }
    let mut j = 0;
    while j < MODEL_ONLY_COLUMNS.len() {
        columns[1 + Role::COUNT + j] = MODEL_ONLY_COLUMNS[j];
        j += 1;
    }
    columns
};

/// The columns of a states-only simulated trace ([`crate::scenario::Output::States`]): time
/// and the four states of the model (phi, phi', p, P_A), in the units of [`MODEL_COLUMNS`].
pub const STATE_COLUMNS: [&str; 5] = [T_S, PHI_RAD, P_PISTON_MPA, P_ACCUMULATOR_MPA, OMEGA_RAD_S];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_role_has_its_slot() {
        for (i, role) in Role::ALL.into_iter().enumerate() {
            assert_eq!(role.index(), i, "{role:?}");
            assert_eq!(ROLE_COLUMNS[role.index()], role.column(), "{role:?}");
            assert_eq!(Role::from_key(role.key()), Some(role));
        }
        assert_eq!(Role::from_key("p_tank"), None);
    }

    #[test]
    fn role_columns_carry_their_unit_as_suffix() {
        for role in Role::ALL {
            let suffix = match role.column_unit() {
                "MPa" => "_mpa",
                "rad" => "_rad",
                "%" => "_pct",
                "degC" => "_c",
                other => panic!("unit {other}"),
            };
            assert_eq!(role.column(), format!("{}{suffix}", role.key()), "{role:?}");
        }
    }

    #[test]
    fn model_columns_are_time_the_roles_then_the_model_only_columns() {
        assert_eq!(
            MODEL_COLUMNS,
            [
                "t_s",
                "phi_rad",
                "p_piston_mpa",
                "p_rod_mpa",
                "p_accumulator_mpa",
                "p_pump_mpa",
                "valve_pct",
                "t_oil_c",
                "omega_rad_s",
                "q_pump_lpm",
                "q_acc_lpm",
                "q_cyl_lpm",
                "q_recup_lpm",
                "q_relief_lpm",
                "sin_beta",
                "cycle",
                "e_pump_kj",
                "e_acc_kj",
                "e_cyl_kj",
                "e_throttle_kj",
                "e_recup_kj",
                "e_potential_kj",
                "e_acc_stored_kj",
            ]
        );
    }
}

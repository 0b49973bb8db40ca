//! The energy bookkeeping of a run: what the `E_*` integrals of [`crate::system`] and the
//! change of the stored energies say about one stretch (a lift, a cycle, a whole run).

use serde::Serialize;

use crate::system::{
    Dynamics, E_ACC, E_CYL, E_FRICTION, E_LEAK, E_PUMP, E_RECUP, E_RELIEF, E_THROTTLE, E_VALVE, N,
    NE,
};

/// Energies of one stretch of a run \[kJ\] (the `E_*` integrals of [`crate::system`] plus the
/// change of the stored energies).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Energies {
    /// Pump energy into the line.
    pub pump_kj: f64,
    /// Accumulator energy delivered into the line (negative when the line charged it).
    pub accumulator_kj: f64,
    /// Hydraulic energy delivered to the boom cylinder.
    pub cylinder_kj: f64,
    /// Throttle (damper) loss.
    pub throttle_kj: f64,
    /// Leakage loss.
    pub leakage_kj: f64,
    /// Relief valve loss.
    pub relief_kj: f64,
    /// Directional valve loss while lowering.
    pub valve_kj: f64,
    /// Energy pumped into the accumulator by the recuperation cylinder.
    pub recuperated_kj: f64,
    /// Friction loss.
    pub friction_kj: f64,
    /// Change of potential energy.
    pub d_potential_kj: f64,
    /// Change of kinetic energy.
    pub d_kinetic_kj: f64,
    /// Change of the energy stored by compressing the line.
    pub d_line_kj: f64,
    /// Change of the energy stored in the accumulator.
    pub d_accumulator_kj: f64,
}

impl Energies {
    /// The energies between the states and integrals (`y0`, `z0`) and (`y1`, `z1`).
    pub(super) fn between(
        dynamics: &Dynamics,
        y0: &[f64; N],
        z0: &[f64; NE],
        y1: &[f64; N],
        z1: &[f64; NE],
    ) -> Energies {
        let d = |i: usize| (z1[i] - z0[i]) / 1e3;
        let s0 = dynamics.stored_energy(y0);
        let s1 = dynamics.stored_energy(y1);
        let ds = |i: usize| (s1[i] - s0[i]) / 1e3;
        Energies {
            pump_kj: d(E_PUMP),
            accumulator_kj: d(E_ACC),
            cylinder_kj: d(E_CYL),
            throttle_kj: d(E_THROTTLE),
            leakage_kj: d(E_LEAK),
            relief_kj: d(E_RELIEF),
            valve_kj: d(E_VALVE),
            recuperated_kj: d(E_RECUP),
            friction_kj: d(E_FRICTION),
            d_potential_kj: ds(0),
            d_kinetic_kj: ds(1),
            d_line_kj: ds(2),
            d_accumulator_kj: ds(3),
        }
    }

    /// Adds another stretch's energies to these.
    pub(super) fn add(&mut self, o: &Energies) {
        self.pump_kj += o.pump_kj;
        self.accumulator_kj += o.accumulator_kj;
        self.cylinder_kj += o.cylinder_kj;
        self.throttle_kj += o.throttle_kj;
        self.leakage_kj += o.leakage_kj;
        self.relief_kj += o.relief_kj;
        self.valve_kj += o.valve_kj;
        self.recuperated_kj += o.recuperated_kj;
        self.friction_kj += o.friction_kj;
        self.d_potential_kj += o.d_potential_kj;
        self.d_kinetic_kj += o.d_kinetic_kj;
        self.d_line_kj += o.d_line_kj;
        self.d_accumulator_kj += o.d_accumulator_kj;
    }

    /// Accumulator energy delivered into the line over the hydraulic energy delivered to the
    /// boom cylinder (the definition of the accumulator's share); 0 when the cylinder
    /// received none, NaN without the energy integrals.
    pub fn accumulator_share(&self) -> f64 {
        if self.cylinder_kj > 0.0 || self.cylinder_kj.is_nan() {
            self.accumulator_kj / self.cylinder_kj
        } else {
            0.0
        }
    }

    /// Energy released by the accumulator: -(change of stored energy) \[kJ\].
    pub fn accumulator_released_kj(&self) -> f64 {
        -self.d_accumulator_kj
    }

    /// Residual of the energy balance, pump + accumulator released = potential gained +
    /// throttle, leakage, relief, valve and friction losses + change of kinetic and line
    /// energy, relative to pump + |released| + recuperated (the recuperated energy is inside
    /// the accumulator's change of stored energy).
    pub fn balance_residual(&self) -> f64 {
        let lhs = self.pump_kj + self.accumulator_released_kj();
        let rhs = self.d_potential_kj
            + self.throttle_kj
            + self.leakage_kj
            + self.relief_kj
            + self.valve_kj
            + self.friction_kj
            + self.d_kinetic_kj
            + self.d_line_kj;
        let scale =
            self.pump_kj.abs() + self.accumulator_released_kj().abs() + self.recuperated_kj.abs();
        if scale == 0.0 {
            0.0
        } else {
            (lhs - rhs) / scale
        }
    }
}

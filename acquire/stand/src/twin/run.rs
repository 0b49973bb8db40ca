//! Runs the twin through a scenario: the operator's moves with cycle-to-cycle variation, the
//! plant on the model crate's Rosenbrock integrator, then what the transducers make of it
//! (pump ripple on the line, each pressure transducer's first-order lag), sampled at 1 kHz.

use hydrobench_model::params::Params;
use hydrobench_model::scenario::{Kind, Scenario};
use hydrobench_model::solver::{Event, Rosenbrock, SolveSpec, SolverStats, Step};
use hydrobench_model::system::Valve;
use hydrobench_model::trace::{self, Trace};

use super::condition::Condition;
use super::params::TwinParams;
use super::plant::{LoadRamp, N, OMEGA, P, PA, PHI, Plant, T_OIL};
use crate::{Error, Result};
use hydrobench_model::noise::Rng;

/// Output grid of the twin \[s\]: the pressures' 1 kHz message rate.
pub const OUTPUT_DT_S: f64 = 1e-3;
const MPA: f64 = 1e6;

/// What one cycle of the twin did (its own figures, before any transducer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwinCycle {
    /// 1-based cycle number.
    pub cycle: usize,
    /// Load of the cycle \[kg\].
    pub load_kg: f64,
    /// The operator's valve ramp of the lift \[s\].
    pub lift_ramp_s: f64,
    /// The operator's valve opening of the lift, fraction of full stroke.
    pub lift_opening: f64,
    /// Highest piston-side pressure of the cycle \[MPa\] (before the transducer).
    pub peak_mpa: f64,
}

/// A simulated run of the twin.
#[derive(Debug, Clone)]
pub struct TwinRun {
    /// The role columns (and `omega_rad_s`, `cycle`) as the transducers see them, 1 kHz.
    pub trace: Trace,
    /// Per cycle.
    pub cycles: Vec<TwinCycle>,
    /// Oil temperature at the start and the end \[degC\].
    pub t_oil_c: (f64, f64),
    /// Solver counters.
    pub stats: SolverStats,
}

struct Driver {
    plant: Plant,
    solver: Rosenbrock<N>,
    t: f64,
    y: [f64; N],
    h: f64,
    stats: SolverStats,
    max_move_s: f64,
    rec: Samples,
}

/// The samples on the output grid, column-wise.
#[derive(Default)]
struct Samples {
    next: usize,
    t: Vec<f64>,
    phi: Vec<f64>,
    omega: Vec<f64>,
    p: Vec<f64>,
    pa: Vec<f64>,
    p_pump: Vec<f64>,
    u: Vec<f64>,
    t_oil: Vec<f64>,
    cycle: Vec<f64>,
    /// Amplitude of the pump's pressure ripple in the line \[Pa\].
    ripple: Vec<f64>,
    current_cycle: f64,
    peak: f64,
}

impl Samples {
    fn take(&mut self, plant: &Plant, step: &Step<N, 0>) {
        loop {
            let t = self.next as f64 * OUTPUT_DT_S;
            if t > step.t1 {
                break;
            }
            if t >= step.t0 || self.next == 0 {
                let y = step.states_at(t.max(step.t0));
                let mut dy = [0.0; N];
                let out = plant.eval(t, &y, &mut dy);
                self.t.push(t);
                self.phi.push(y[PHI]);
                self.omega.push(y[OMEGA]);
                self.p.push(y[P]);
                self.pa.push(y[PA]);
                self.p_pump.push(out.p_pump);
                self.u.push(plant.valve.at(t));
                self.t_oil.push(y[T_OIL]);
                self.cycle.push(self.current_cycle);
                // The pump's pressure ripple, a fraction of its outlet pressure, reaches the
                // line as far as the valve connects the pump to it.
                self.ripple
                    .push(plant.twin.ripple_fraction * out.opening.max(0.0) * out.p_pump);
                self.peak = self.peak.max(y[P]);
            }
            self.next += 1;
        }
    }
}

impl Driver {
    fn segment(
        &mut self,
        valve: Valve,
        duration: f64,
        event: Option<Event<'_, N>>,
    ) -> Result<bool> {
        self.plant.valve = valve;
        let plant = &self.plant;
        let rec = &mut self.rec;
        let mut sink = |s: &Step<N, 0>| rec.take(plant, s);
        let spec = SolveSpec {
            sys: plant,
            t0: self.t,
            y0: self.y,
            z0: [],
            event,
            stats: &mut self.stats,
            sink: &mut sink,
        };
        let out = self
            .solver
            .solve(spec, self.t + duration, self.h)
            .map_err(|e| Error::Twin {
                file: "stand twin".into(),
                reason: format!("simulation failed: {e}"),
            })?;
        self.t = out.t;
        self.y = out.y;
        self.h = out.h_next;
        Ok(out.event)
    }

    fn dwell(&mut self, s: f64) -> Result<()> {
        self.segment(Valve::constant(0.0), s, None).map(|_| ())
    }

    /// Opens the valve to `u` over `ramp` s, holds it until phi reaches `target`, closes it
    /// over `ramp` s; returns the time the valve was commanded open.
    fn mov(&mut self, u: f64, ramp: f64, target: f64) -> Result<f64> {
        let lifting = u > 0.0;
        let ev_lift = move |y: &[f64; N]| y[PHI] - target;
        let ev_lower = move |y: &[f64; N]| target - y[PHI];
        let ev: Event<'_, N> = if lifting { &ev_lift } else { &ev_lower };
        let t_open = self.t;
        let opening = Valve {
            t0: self.t,
            t1: self.t + ramp,
            u0: 0.0,
            u1: u,
        };
        let mut u_close = u;
        if self.segment(opening, ramp, Some(ev))? {
            u_close = self.plant.valve.at(self.t);
        } else if !self.segment(Valve::constant(u), self.max_move_s, Some(ev))? {
            return Err(Error::Twin {
                file: "stand twin".into(),
                reason: format!(
                    "the boom did not reach {target:.3} rad within {} s ({}; phi = {:.3} rad)",
                    self.max_move_s,
                    if lifting { "lift" } else { "lower" },
                    self.y[PHI]
                ),
            });
        }
        let moved = self.t - t_open;
        self.segment(
            Valve {
                t0: self.t,
                t1: self.t + ramp,
                u0: u_close,
                u1: 0.0,
            },
            ramp,
            None,
        )?;
        Ok(moved)
    }
}

/// The operator's ramp time and opening for one move: the scenario's ramp times ramp_factor
/// times 1 + ramp_sd z (kept within \[0.4, 2\]), the opening 1 - opening_sd |z| (at least 0.5).
fn operator(rng: &mut Rng, ramp_s: f64, full: f64, tw: &TwinParams) -> (f64, f64) {
    let ramp = ramp_s * tw.ramp_factor * (1.0 + tw.ramp_sd * rng.normal()).clamp(0.4, 2.0);
    let opening = full * (1.0 - tw.opening_sd * rng.normal().abs()).max(0.5);
    (ramp, opening)
}

/// Simulates the twin (`params`: the stand's design data, `twin`: its effects, both with
/// the condition already applied) through `scenario`; `seed` drives the operator.
pub fn simulate(
    params: &Params,
    twin: &TwinParams,
    scenario: &Scenario,
    accumulator: bool,
    seed: u64,
) -> Result<TwinRun> {
    let first = scenario
        .loads_kg
        .first()
        .copied()
        .unwrap_or(params.g_logs / params.g);
    let plant = Plant::new(params, twin, accumulator, first);
    let phi0 = scenario.phi_start_rad;
    let y0 = [
        phi0,
        0.0,
        plant.holding_pressure(phi0, first),
        scenario.p_accumulator_start_mpa * MPA,
        0.0,
        0.0,
        scenario.t_oil_c,
    ];
    if accumulator && y0[PA] < params.p0 {
        return Err(Error::Twin {
            file: "stand twin".into(),
            reason: format!(
                "the accumulator starts at {} MPa, below its precharge {} MPa",
                scenario.p_accumulator_start_mpa,
                params.p0 / MPA
            ),
        });
    }
    let solver = Rosenbrock {
        rtol: 1e-6,
        atol: [1e-7, 1e-6, 50.0, 50.0, 1e-6, 1e-4, 1e-4],
        h_max: 0.01,
        max_steps: 50_000_000,
        scale: [1.0, 0.1, 1e7, 1e7, 1.0, 10.0, 40.0],
    };
    let duration = scenario.t_end_s.max(1.0);
    let rows = (duration / OUTPUT_DT_S) as usize + 16;
    let mut d = Driver {
        plant,
        solver,
        t: 0.0,
        y: y0,
        h: 1e-4,
        stats: SolverStats::default(),
        max_move_s: scenario.max_move_s,
        rec: Samples {
            current_cycle: 1.0,
            peak: f64::NEG_INFINITY,
            t: Vec::with_capacity(rows),
            ..Samples::default()
        },
    };
    let mut rng = Rng::new(seed ^ 0x7417_5eed);
    let (lift_u, lower_u) = (
        scenario.valve_lift_pct / 100.0,
        scenario.valve_lower_pct / 100.0,
    );
    let n_cycles = match scenario.kind {
        Kind::Lift => 1,
        Kind::BenchSeries => scenario.cycles,
    };
    let mut cycles = Vec::with_capacity(n_cycles);
    let mut mass = first;
    for c in 0..n_cycles {
        d.rec.current_cycle = (c + 1) as f64;
        d.rec.peak = f64::NEG_INFINITY;
        let load = scenario.loads_kg.get(c).copied().unwrap_or(mass);
        // The next bundle is picked up while the boom is held: a smooth exchange over the
        // dwell (the line follows through the oil's compliance).
        d.plant.load = LoadRamp {
            t0: d.t,
            t1: d.t + scenario.dwell_s,
            m0: mass,
            m1: load,
        };
        mass = load;
        d.dwell(scenario.dwell_s)?;
        d.plant.load = LoadRamp::constant(mass);
        if scenario.kind == Kind::BenchSeries {
            let (ramp, open) = operator(&mut rng, scenario.ramp_s, lower_u, twin);
            d.mov(-open, ramp, scenario.phi_bottom_rad)?;
            d.dwell(scenario.dwell_s)?;
        }
        let (ramp, open) = operator(&mut rng, scenario.ramp_s, lift_u, twin);
        d.mov(open, ramp, scenario.phi_top_rad)?;
        let rest = match scenario.kind {
            Kind::Lift => (scenario.t_end_s - d.t).max(scenario.dwell_s),
            Kind::BenchSeries => scenario.dwell_s,
        };
        d.dwell(rest)?;
        cycles.push(TwinCycle {
            cycle: c + 1,
            load_kg: load,
            lift_ramp_s: ramp,
            lift_opening: open,
            peak_mpa: d.rec.peak / MPA,
        });
    }
    let t_oil_c = (scenario.t_oil_c, d.y[T_OIL]);
    let stats = d.stats;
    Ok(TwinRun {
        trace: transducers(d.rec, &d.plant),
        cycles,
        t_oil_c,
        stats,
    })
}

/// The trace the transducers give: the pump's ripple (at z n) added to the line and pump pressures,
/// then each pressure through a first-order lag of time constant `sensor_tau`, integrated
/// exactly for an input linear between samples.
fn transducers(s: Samples, plant: &Plant) -> Trace {
    let tw = &plant.twin;
    let w = std::f64::consts::TAU * tw.pump_pistons * plant.params.n_n;
    let ripple: Vec<f64> =
        s.t.iter()
            .zip(&s.ripple)
            .map(|(t, a)| a * (w * t).sin())
            .collect();
    let with_ripple =
        |x: &[f64]| -> Vec<f64> { x.iter().zip(&ripple).map(|(x, r)| (x + r) / MPA).collect() };
    let p_rod = vec![plant.params.p_return / MPA; s.t.len()];
    let mut trace = Trace::new(s.t.clone());
    trace.set_column(trace::PHI_RAD, s.phi);
    trace.set_column(
        trace::P_PISTON_MPA,
        first_order_lag(&s.t, &with_ripple(&s.p), tw.sensor_tau),
    );
    trace.set_column(trace::P_ROD_MPA, p_rod);
    trace.set_column(
        trace::P_ACCUMULATOR_MPA,
        first_order_lag(
            &s.t,
            &s.pa.iter().map(|x| x / MPA).collect::<Vec<_>>(),
            tw.sensor_tau,
        ),
    );
    trace.set_column(
        trace::P_PUMP_MPA,
        first_order_lag(&s.t, &with_ripple(&s.p_pump), tw.sensor_tau),
    );
    trace.set_column(trace::VALVE_PCT, s.u.iter().map(|u| u * 100.0).collect());
    trace.set_column(trace::T_OIL_C, s.t_oil);
    trace.set_column(trace::OMEGA_RAD_S, s.omega);
    trace.set_column(trace::CYCLE, s.cycle);
    trace
}

/// `x` sampled at `t` through tau y' + y = x, exact for x linear between samples, starting
/// settled at x\[0\].
pub fn first_order_lag(t: &[f64], x: &[f64], tau: f64) -> Vec<f64> {
    let mut y = Vec::with_capacity(x.len());
    let Some(&x0) = x.first() else { return y };
    let mut last = x0;
    y.push(x0);
    for i in 1..x.len() {
        let dt = t[i] - t[i - 1];
        let m = (x[i] - x[i - 1]) / dt;
        let e = (-dt / tau).exp();
        // y(t) = x(t) - tau m + (y0 - x0 + tau m) e^(-dt/tau) for x = x0 + m (t - t0).
        last = x[i] - tau * m + (last - x[i - 1] + tau * m) * e;
        y.push(last);
    }
    y
}

/// Runs the twin in `condition` through `scenario` (`seed`: the operator's variation).
pub fn run(
    params: &Params,
    twin: &TwinParams,
    condition: &Condition,
    scenario: &Scenario,
    accumulator: bool,
    seed: u64,
) -> Result<TwinRun> {
    let (params, twin) = condition.apply(params, twin)?;
    simulate(&params, &twin, scenario, accumulator, seed)
}

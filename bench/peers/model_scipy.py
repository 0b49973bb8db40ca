"""The Python peer of the model workload: scipy's solve_ivp on the same equations.

A transcription of hydrobench's model (model/src/system/, equations (1)-(3) in their
physical form with the sign errata of docs/model.md: physical sign of the compressibility term, signed
regularised square root in the throttle law) and of its scenario runner (model/src/scenario/:
dwell, valve ramp up to the target angle as a terminal event, hold, ramp down, dwell). The
parameters are read from data/params/lv184a10.toml and the scenarios from data/scenarios/, the
same files the Rust crate compiles in. Only the four states are integrated; hydrobench also
carries nine energy quadratures, which this peer leaves out (less work for the peer).

    python model_scipy.py --case paper-lift --method Radau --rtol 1e-6 --repeats 5 --out x.json

Absolute tolerances are hydrobench's: rtol times the state scales (1 rad, 0.1 rad/s, 10 MPa,
10 MPa). The Jacobian is the closed form hydrobench's solver uses (system/jacobian.rs
Dynamics::jacobian, transcribed in Model.jac_function), passed as solve_ivp's `jac`
(Radau, BDF, LSODA use it); `--jacobian differences` leaves it to solve_ivp's finite
differences instead. Timed: the solve_ivp calls of one run, not the imports or the file
reading, as CPU time of the thread (time.thread_time; "seconds" is the mean over the
repeats, as hydrobench's bench_model reports it), and as wall time ("seconds_wall", the
median). CPU time because a 30-200 ms solve on this shared 2-core machine is
preempted in most repetitions (at load 6 its wall time was twice its CPU time, 53 vs 28 ms
for LSODA on the lift), while hydrobench's 0.3 ms solves mostly run between preemptions
(their median wall time is their CPU time): wall against wall would credit hydrobench
with the machine's load.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

REPO = Path(__file__).resolve().parents[2]
MPA = 1e6
SCALE = (1.0, 0.1, 1e7, 1e7)  # scenario/runner.rs SCALE: tolerances are rtol * SCALE


def load_params(path: Path) -> dict[str, float]:
    return {k: v["value"] for k, v in tomllib.loads(path.read_text()).items()}


def scenario(case: str) -> dict:
    if case == "paper-lift":
        return tomllib.loads((REPO / "data/scenarios/paper-lift.toml").read_text())
    if case == "bench-cycle":
        s = tomllib.loads((REPO / "data/scenarios/bench-series.toml").read_text())
        s["cycles"] = 1
        s["loads_kg"] = s["loads_kg"][:1]
        return s
    raise SystemExit(f"unknown case {case!r} (paper-lift, bench-cycle)")


class Valve:
    """system/mod.rs Valve: linear from u0 at t0 to u1 at t1, constant outside."""

    def __init__(self, t0: float, t1: float, u0: float, u1: float):
        self.t0, self.t1, self.u0, self.u1 = t0, t1, u0, u1

    def at(self, t: float) -> float:
        if self.t1 <= self.t0:
            return self.u1
        s = min(max((t - self.t0) / (self.t1 - self.t0), 0.0), 1.0)
        return self.u0 + (self.u1 - self.u0) * s


def constant(u: float) -> Valve:
    return Valve(0.0, 0.0, u, u)


class Model:
    """system/mod.rs Dynamics with the accumulator connected."""

    def __init__(self, p: dict[str, float]):
        self.p = p
        self.area = math.pi * p["d_c"] ** 2 / 4.0
        self.area_p = math.pi * p["d_p"] ** 2 / 4.0
        # eq. (2): k_ak = mu pi d_ak^2 / 4 sqrt(2 / rho)
        self.k_throttle = p["mu"] * (math.pi * p["d_ak"] ** 2 / 4.0) * math.sqrt(2.0 / p["rho"])
        self.q_nominal = p["q_n"] * p["n_n"]
        self.line_compliance = p["V_sum"] / p["E_red"]
        self.set_load(p["G_logs"], p["J_logs"])
        self.valve = constant(0.0)

    def set_load(self, g_logs: float, j_logs: float) -> None:
        p = self.p
        self.j_total = j_logs + p["J_stick"] + p["J_boom"]
        self.m_g = g_logs * p["L"] + p["G_stick"] * p["l_stick"] + p["G_boom"] * p["l_boom"]

    def set_load_mass(self, m: float) -> None:
        self.set_load(m * self.p["g"], m * self.p["L"] ** 2)

    def arm(self, phi: float) -> float:
        # eq. (3): r = l sin(beta), sin(beta) = b1 sin(gamma + phi) / s
        p = self.p
        l, b1, gp = p["l"], p["b1"], p["gamma"] + phi
        s = math.sqrt(l * l + b1 * b1 - 2.0 * l * b1 * math.cos(gp))
        return l * b1 * math.sin(gp) / s

    def holding_pressure(self, phi: float) -> float:
        return self.m_g * math.cos(phi - self.p["alpha"]) / (self.area * self.arm(phi))

    def rhs_function(self):
        """The right-hand side as a closure over plain floats (the fast way in Python)."""
        p = self.p
        l, b1, gamma, alpha = p["l"], p["b1"], p["gamma"], p["alpha"]
        ll_bb, two_lb, lb1 = l * l + b1 * b1, 2.0 * l * b1, l * b1
        area, area_p, j_total, m_g = self.area, self.area_p, self.j_total, self.m_g
        k_thr, q_nom, comp = self.k_throttle, self.q_nominal, self.line_compliance
        p0, p_cr, p_cr2, v0, kk, e_liq = p["P0"], p["p_cr"], p["p_cr"] ** 2, p["V0"], p["K"], p["E_liq"]
        inv_k = 1.0 / kk
        om_chk2 = p["omega_check"] ** 2
        k_relief, p_relief, band = p["k_relief"], p["p_relief"], p["relief_band"]
        k_valve, p_return, a_y, c_visc = p["k_valve"], p["p_return"], p["a_y"], p["c_visc"]
        v = self.valve
        sqrt, cos, sin = math.sqrt, math.cos, math.sin

        def f(t, y):
            phi, omega, pl, pa = y
            u = v.at(t)
            gp = gamma + phi
            arm = lb1 * sin(gp) / sqrt(ll_bb - two_lb * cos(gp))
            lift = u if u > 0.0 else 0.0
            lower = -u if u < 0.0 else 0.0
            q_pump = q_nom * lift
            # eq. (2) with sign, regularised: ssqrt(x) = x / (x^2 + p_cr^2)^(1/4)
            if lift > 0.0:
                x = pa - pl
                q_acc = k_thr * lift * x / sqrt(sqrt(x * x + p_cr2))
                if q_acc > 0.0:
                    # empty_factor: smoothstep of (P_A - P0) / p_cr on [0, 1]
                    e = min(max((pa - p0) / p_cr, 0.0), 1.0)
                    q_acc *= e * e * (3.0 - 2.0 * e)
            else:
                q_acc = 0.0
            q_cyl = area * arm * omega
            if omega < 0.0:
                recup_open = omega * omega / (omega * omega + om_chk2)
                q_recup = recup_open * area_p * arm * (-omega)
            else:
                recup_open = 0.0
                q_recup = 0.0
            x = pl - p_relief
            if x <= 0.0:
                q_relief = 0.0
            elif x < band:
                q_relief = k_relief * x * x / (2.0 * band)
            else:
                q_relief = k_relief * (x - band / 2.0)
            x = pl - p_return
            q_valve = k_valve * lower * x / sqrt(sqrt(x * x + p_cr2))
            q_leak = a_y * pl
            t_recup = pa * area_p * arm * recup_open
            # eq. (1), line 1, with viscous friction and the recuperation torque
            torque = area * arm * pl - m_g * cos(phi - alpha) + t_recup - c_visc * omega
            # eq. (1), line 2, physical sign: (V/E) p' = Q_pump + Q_acc - A r phi' - a_y p - ...
            dp = (q_pump + q_acc - q_cyl - q_leak - q_relief - q_valve) / comp
            # eq. (1), line 3: C(P_A) P_A' = Q_recup - Q_acc
            xg = 1.0 if pa <= p0 else (p0 / pa) ** inv_k
            c_acc = v0 * ((1.0 - xg) / e_liq + xg / (kk * pa))
            return [omega, torque / j_total, dp, (q_recup - q_acc) / c_acc]

        return f

    def jac_function(self):
        """df/dy of rhs_function in closed form (system/jacobian.rs Dynamics::jacobian, states only)."""
        p = self.p
        l, b1, gamma, alpha = p["l"], p["b1"], p["gamma"], p["alpha"]
        ll_bb, two_lb, lb1 = l * l + b1 * b1, 2.0 * l * b1, l * b1
        area, area_p, j_total, m_g = self.area, self.area_p, self.j_total, self.m_g
        k_thr, comp = self.k_throttle, self.line_compliance
        p0, p_cr, p_cr2, v0, kk, e_liq = p["P0"], p["p_cr"], p["p_cr"] ** 2, p["V0"], p["K"], p["E_liq"]
        inv_k = 1.0 / kk
        om_chk2 = p["omega_check"] ** 2
        k_relief, p_relief, band = p["k_relief"], p["p_relief"], p["relief_band"]
        k_valve, p_return, a_y, c_visc = p["k_valve"], p["p_return"], p["a_y"], p["c_visc"]
        v = self.valve
        sqrt, cos, sin = math.sqrt, math.cos, math.sin
        array = np.array

        def ssqrt_and_slope(x):
            # ssqrt(x) = x (x^2 + c^2)^(-1/4), d/dx = (x^2 + 2 c^2) / (2 (x^2 + c^2)^(5/4))
            r = x * x + p_cr2
            q = sqrt(sqrt(r))
            return x / q, (x * x + 2.0 * p_cr2) / (2.0 * r * q)

        def jac(t, y):
            phi, omega, pl, pa = y
            u = v.at(t)
            gp = gamma + phi
            sg, cg = sin(gp), cos(gp)
            s = sqrt(ll_bb - two_lb * cg)
            arm = lb1 * sg / s
            d_arm = (lb1 * cg - arm * arm) / s  # ds/dphi = arm
            lift = u if u > 0.0 else 0.0
            lower = -u if u < 0.0 else 0.0
            q_acc = dqa_dp = dqa_dpa = 0.0
            if lift > 0.0:
                x = pa - pl
                ss, dss = ssqrt_and_slope(x)
                e, de = 1.0, 0.0
                if x > 0.0:
                    xe = (pa - p0) / p_cr
                    if 0.0 < xe < 1.0:
                        e, de = xe * xe * (3.0 - 2.0 * xe), 6.0 * xe * (1.0 - xe) / p_cr
                    else:
                        e = min(max(xe, 0.0), 1.0)
                q_acc = k_thr * lift * ss * e
                dqa_dp = -k_thr * lift * dss * e
                dqa_dpa = k_thr * lift * (dss * e + ss * de)
            if omega < 0.0:
                w = -omega
                den = w * w + om_chk2
                opening = w * w / den
                d_open = -2.0 * w * om_chk2 / (den * den)  # d opening / d omega
                q_recup = opening * area_p * arm * w
                dqr_dphi = opening * area_p * d_arm * w
                dqr_dom = area_p * arm * (d_open * w - opening)
            else:
                opening = d_open = q_recup = dqr_dphi = dqr_dom = 0.0
            x = pl - p_relief
            dqrel = 0.0 if x <= 0.0 else (k_relief * x / band if x < band else k_relief)
            dqv = 0.0
            if lower > 0.0:
                dqv = k_valve * lower * ssqrt_and_slope(pl - p_return)[1]
            xg = 1.0 if pa <= p0 else (p0 / pa) ** inv_k
            dxg = 0.0 if pa <= p0 else -xg / (kk * pa)
            c_acc = v0 * ((1.0 - xg) / e_liq + xg / (kk * pa))
            dc_acc = v0 * (-dxg / e_liq + dxg / (kk * pa) - xg / (kk * pa * pa))
            net = q_recup - q_acc
            return array([
                [0.0, 1.0, 0.0, 0.0],
                [(area * d_arm * pl + m_g * sin(phi - alpha) + pa * area_p * d_arm * opening) / j_total,
                 (pa * area_p * arm * d_open - c_visc) / j_total,
                 area * arm / j_total,
                 area_p * arm * opening / j_total],
                [-area * d_arm * omega / comp, -area * arm / comp,
                 (dqa_dp - a_y - dqrel - dqv) / comp, dqa_dpa / comp],
                [dqr_dphi / c_acc, dqr_dom / c_acc, -dqa_dp / c_acc,
                 -dqa_dpa / c_acc - net * dc_acc / (c_acc * c_acc)],
            ])

        return jac


class Runner:
    """scenario/runner.rs Runner: segments with a valve command, terminal angle events."""

    def __init__(self, model: Model, y0, dt: float, method: str, rtol: float, jacobian: bool):
        self.model, self.method, self.rtol, self.jacobian = model, method, rtol, jacobian
        self.atol = [rtol * s for s in SCALE]
        self.t, self.y = 0.0, list(y0)
        self.dt, self.next = dt, 0
        self.rows: list[tuple[float, float, float, float, float]] = []
        self.solve_seconds = 0.0
        self.wall_seconds = 0.0
        self.nfev = 0
        self.njev = 0

    def segment(self, valve: Valve, duration: float, target: float | None, lifting: bool) -> bool:
        self.model.valve = valve
        t0, t1 = self.t, self.t + duration
        # Output grid points k dt in [t0, t1] not taken yet (Recorder::take).
        k = self.next
        grid = []
        while k * self.dt <= t1 + 1e-12:
            if k * self.dt + 1e-12 >= t0:
                grid.append(min(max(k * self.dt, t0), t1))
            k += 1
        events = None
        if target is not None:
            if lifting:
                def ev(t, y):
                    return y[0] - target
            else:
                def ev(t, y):
                    return target - y[0]
            ev.terminal = True
            ev.direction = 1.0
            events = [ev]
        # The segment's end is evaluated too (the start of the next segment).
        t_eval = grid if grid and grid[-1] >= t1 else grid + [t1]
        fun = self.model.rhs_function()
        # The explicit methods (RK45, DOP853) take no Jacobian.
        jac = {"jac": self.model.jac_function()} if self.jacobian else {}
        started, started_wall = time.thread_time(), time.perf_counter()
        sol = solve_ivp(
            fun, (t0, t1), self.y, method=self.method, rtol=self.rtol, atol=self.atol,
            t_eval=t_eval, events=events, **jac,
        )
        self.solve_seconds += time.thread_time() - started
        self.wall_seconds += time.perf_counter() - started_wall
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp {self.method} failed in [{t0}, {t1}] s: {sol.message}")
        self.nfev += int(sol.nfev)
        self.njev += int(sol.njev)
        n = min(len(sol.t), len(grid))
        self.rows.extend(zip(sol.t[:n], *sol.y[:, :n]))
        self.next += n
        hit = sol.status == 1
        if hit:
            self.t = float(sol.t_events[0][0])
            self.y = [float(v) for v in sol.y_events[0][0]]
        else:
            self.t = t1
            self.y = [float(v) for v in sol.y[:, -1]]
        return hit

    def mov(self, u: float, target: float, ramp: float, max_s: float) -> float:
        lifting = u > 0.0
        t_open = self.t
        hit = self.segment(Valve(self.t, self.t + ramp, 0.0, u), ramp, target, lifting)
        u_close = u
        if hit:
            u_close = self.model.valve.at(self.t)
        elif not self.segment(constant(u), max_s, target, lifting):
            raise RuntimeError(f"target {target} rad not reached in {max_s} s")
        move_time = self.t - t_open
        self.segment(Valve(self.t, self.t + ramp, u_close, 0.0), ramp, None, lifting)
        return move_time

    def dwell(self, duration: float) -> None:
        if duration > 0.0:
            self.segment(constant(0.0), duration, None, False)


def run(params: dict[str, float], scen: dict, method: str, rtol: float,
        jacobian: bool) -> Runner:
    """scenario/moves.rs run() for one cycle with the accumulator (lift or bench cycle)."""
    model = Model(params)
    if scen["loads_kg"]:
        model.set_load_mass(scen["loads_kg"][0])
    phi0 = scen["phi_start_rad"]
    y0 = [phi0, 0.0, model.holding_pressure(phi0), scen["p_accumulator_start_mpa"] * MPA]
    r = Runner(model, y0, scen["output_dt_s"], method, rtol, jacobian)
    ramp, max_s, dwell = scen["ramp_s"], scen["max_move_s"], scen["dwell_s"]
    r.dwell(dwell)
    if scen["kind"] == "bench-series":
        r.mov(-scen["valve_lower_pct"] / 100.0, scen["phi_bottom_rad"], ramp, max_s)
        r.dwell(dwell)
    r.mov(scen["valve_lift_pct"] / 100.0, scen["phi_top_rad"], ramp, max_s)
    if scen["kind"] == "lift":
        r.dwell(max(scen["t_end_s"] - r.t, dwell))
    else:
        r.dwell(dwell)
    return r


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", required=True, choices=["paper-lift", "bench-cycle"])
    ap.add_argument("--method", required=True, help="solve_ivp method: Radau, LSODA, DOP853, BDF, ...")
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--jacobian", choices=["closed-form", "differences"], default="closed-form",
                    help="closed-form: Model.jac_function as solve_ivp's jac (implicit methods)")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--params", type=Path, default=REPO / "data/params/lv184a10.toml")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args()
    params = load_params(a.params)
    scen = scenario(a.case)
    times, walls = [], []
    r = None
    jacobian = a.jacobian == "closed-form" and a.method in ("Radau", "BDF", "LSODA")
    for _ in range(max(a.repeats, 1)):
        r = run(params, scen, a.method, a.rtol, jacobian)
        times.append(r.solve_seconds)
        walls.append(r.wall_seconds)
    times.sort()
    walls.sort()
    rows = np.array(r.rows)
    t, phi, omega, p, pa = rows.T
    i_peak = int(np.argmax(p))
    out = {
        "case": a.case,
        "solver": f"scipy {a.method}",
        "rtol": a.rtol,
        "seconds": sum(times) / len(times),
        "seconds_median": times[len(times) // 2],
        "repeats": len(times),
        "seconds_min": times[0],
        "seconds_wall": walls[len(walls) // 2],
        "timing": "thread CPU time, mean over the repeats (time.thread_time)",
        "peak_pressure_mpa": p[i_peak] / MPA,
        "peak_time_s": t[i_peak],
        "final": {
            "t_s": t[-1], "phi_rad": phi[-1], "omega_rad_s": omega[-1],
            "p_mpa": p[-1] / MPA, "pa_mpa": pa[-1] / MPA,
        },
        "rhs_evals": r.nfev,
        "jacobian_evals": r.njev,
        "jacobian": "closed form (jac=)" if jacobian else "solve_ivp's finite differences",
        "grid": {
            "t_s": t.tolist(), "phi_rad": phi.tolist(),
            "p_mpa": (p / MPA).tolist(), "pa_mpa": (pa / MPA).tolist(),
        },
    }
    a.out.write_text(json.dumps(out) + "\n")
    print(
        f"{a.case} scipy {a.method} rtol {a.rtol:g}: {out['seconds'] * 1e3:.1f} ms CPU "
        f"({out['seconds_wall'] * 1e3:.1f} ms wall median) per solve over "
        f"{len(times)} solves, peak {out['peak_pressure_mpa']:.6f} MPa, {r.nfev} rhs evals, "
        f"{r.njev} jacobians ({out['jacobian']})",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

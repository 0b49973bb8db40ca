"""Workload 3, model: the paper's calculated case and one bench cycle, hydrobench's solvers
against scipy's solve_ivp on the same equations (bench/peers/model_scipy.py).

Cases (both with the accumulator): `paper-lift` (data/scenarios/paper-lift.toml, 10 s) and
`bench-cycle` (the first cycle of data/scenarios/bench-series.toml: lower with 560 kg, lift;
11.4 s). The answers are the line pressure p, the angle phi and the accumulator pressure on
the scenario's 2 ms output grid, the peak of p on that grid and the final state.

Same work on both sides: every contender integrates the four states and records them on
the grid (hydrobench's `--output states-without-energies`, scipy's `t_eval`), and both
implicit solvers get the model's closed-form Jacobian (hydrobench's Dynamics::jacobian;
scipy's `jac=`, the same formulas transcribed in bench/peers/model_scipy.py). Two more
hydrobench lines show the same solve doing more: "+ energies" also integrates the nine
energy quadratures of the run's summary (`--output states`, what sweeps use), "full trace"
records all 23 columns of `hydrobench simulate` (flows, valve, cumulative and stored
energies at every sample). check() requires their grids to equal the states-only one bit
for bit.

Reference: hydrobench's Rosenbrock at rtol 1e-10 and scipy DOP853 at rtol 1e-11 (prepare);
check() requires them to agree to 1e-6 relative (they agree to ~1e-10: the Python
transcription computes the Rust model) and every contender to stay within the error its
accuracy claims (CLAIMS, about twice the error measured when the claims were set).
"Equal accuracy" contenders are scipy at the loosest rtol whose scaled error is at most
hydrobench's at rtol 1e-6, the scaled error being max(|dp| / 10 MPa, |dphi| / 1 rad,
|dP_A| / 10 MPa) over the grid: the norm both solvers' tolerances control (atol = rtol x
these scales). It is dominated by p here. LSODA needs a tighter rtol, Radau gets a looser one
on the lift; check() fails when they are no longer at least as accurate.

The paper's scheme (forward differences, first order) runs at the step of the ladder 1e-4,
1e-5, 1e-6, 5e-7 s with the smallest error: its pressure error is ~90 h MPa/s down to
h = 1e-6 s (9e-5 MPa on the lift, 1.8e-4 MPa on the cycle), and at 5e-7 s round-off in its
second-difference recurrence makes it larger again (1.5e-3 MPa on the lift), so no step
reaches hydrobench's accuracy at rtol 1e-6; 1e-6 s (1e7 steps for 10 s) comes closest.

Model runs take milliseconds, so each contender repeats its solve in-process and reports the
time of one solve (timing = "reported"): the thread's CPU time, mean over the repeats, on
both sides (the machine is shared: wall clocks also count the other programs' turns, which
inflated the peers' 30-200 ms solves 2x and hydrobench's 0.3 ms ones by up to 35 %; the
wall-clock medians are in the out files as seconds_wall).
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np

from workloads.common import Context, Contender

TITLE = "model: paper-lift (10 s) and a bench cycle (11.4 s), with accumulator"

CASES = {"paper-lift": "lift", "bench-cycle": "cycle"}
HB_RTOL = 1e-6
# The paper's scheme: the step with the smallest error on the ladder 1e-4, 1e-5, 1e-6, 5e-7 s
# (module doc): its pressure error falls as 87 h MPa/s down to 1e-6 s; at 5e-7 s round-off in
# the recurrence phi_{i+2} = 2 phi_{i+1} - phi_i + h^2 phi'' makes it larger again.
PAPER_STEP = 1e-6
REF_RTOL_RUST = 1e-10
REF_RTOL_SCIPY = 1e-11
REF_AGREE = 1e-6  # relative agreement of the two references
# scipy at equal accuracy: the loosest rtol of the ladder 1e-5, 5e-6, 3e-6, 2e-6, 1e-6, 5e-7,
# 3e-7, 2e-7, 1e-7, 5e-8, 3e-8, 1e-8 whose scaled error (SCALES) is at most hydrobench's at
# rtol 1e-6 (measured with bench/peers/model_scipy.py; check() re-verifies it every run).
SCALES = {"p": 10.0, "phi": 1.0, "pa": 10.0}  # MPa, rad, MPa: scenario/runner.rs SCALE
MATCHED = {
    "paper-lift": {"LSODA": 1e-7, "Radau": 5e-6},
    "bench-cycle": {"LSODA": 1e-8, "Radau": 5e-7},
}

# (key, label, solver, setting, equal-accuracy peer?); setting None: from MATCHED.
# hydrobench's --output per key (the others: states-without-energies, scipy's work).
OUTPUT = {"rb_energies": "states", "rb_full": "full"}
SOLVES = [
    ("rb", "hydrobench Rosenbrock rtol 1e-6 (states)", "rosenbrock", HB_RTOL, False),
    ("rb_energies", "hydrobench Rosenbrock rtol 1e-6, + energies", "rosenbrock", HB_RTOL,
     False),
    ("rb_full", "hydrobench Rosenbrock rtol 1e-6, full trace", "rosenbrock", HB_RTOL, False),
    ("paper", f"hydrobench paper scheme h={PAPER_STEP:g}", "paper", PAPER_STEP, False),
    ("radau", "scipy Radau rtol 1e-6", "Radau", 1e-6, False),
    ("lsoda", "scipy LSODA rtol 1e-6", "LSODA", 1e-6, False),
    ("radau_eq", "scipy Radau equal accuracy", "Radau", None, True),
    ("lsoda_eq", "scipy LSODA equal accuracy", "LSODA", None, True),
]

# Claimed accuracy against the reference (about twice the larger error of the two cases when
# these were set): max |error| of p [MPa], phi [rad] and pa [MPa] on the grid and of the peak
# pressure [MPa]. The final state is judged with the same p/phi/pa limits.
CLAIMS = {
    "rb": {"p": 1e-4, "phi": 1e-7, "pa": 2e-6, "peak": 1e-5},
    "rb_energies": {"p": 1e-4, "phi": 1e-7, "pa": 2e-6, "peak": 1e-5},
    "rb_full": {"p": 1e-4, "phi": 1e-7, "pa": 2e-6, "peak": 1e-5},
    "paper": {"p": 5e-4, "phi": 2e-6, "pa": 2e-5, "peak": 3e-5},
    "radau": {"p": 3e-5, "phi": 3e-7, "pa": 5e-6, "peak": 2e-5},
    "lsoda": {"p": 2e-3, "phi": 1e-5, "pa": 1e-4, "peak": 1e-4},
    "radau_eq": {"p": 1e-4, "phi": 5e-7, "pa": 5e-6, "peak": 2e-5},
    "lsoda_eq": {"p": 1e-4, "phi": 2e-7, "pa": 2e-6, "peak": 1e-5},
}


def _setting(case: str, key: str) -> float:
    _, _, solver, setting, _ = next(s for s in SOLVES if s[0] == key)
    return MATCHED[case][solver] if setting is None else setting


def _name(case: str, key: str) -> str:
    label = next(s[1] for s in SOLVES if s[0] == key)
    if key.endswith("_eq"):
        label = label.replace("equal accuracy", f"rtol {_setting(case, key):g} (equal acc.)")
    return f"{CASES[case]}: {label}"


def _argv(ctx: Context, case: str, solver: str, setting: float, repeats: int, out: Path,
          output: str = "states-without-energies"):
    if solver in ("rosenbrock", "paper"):
        flag = "--rtol" if solver == "rosenbrock" else "--step"
        return [str(ctx.bin("bench_model")), "--case", case, "--solver", solver,
                flag, repr(setting), "--output", output, "--repeats", str(repeats),
                "--out", str(out)]
    return [str(ctx.python), str(ctx.repo / "bench/peers/model_scipy.py"), "--case", case,
            "--method", solver, "--rtol", repr(setting), "--repeats", str(repeats),
            "--out", str(out)]


def _ref_paths(ctx: Context, case: str) -> tuple[Path, Path]:
    return ctx.work / f"ref_{case}_rust.json", ctx.work / f"ref_{case}_scipy.json"


def prepare(ctx: Context) -> None:
    """The references: cheap (tens of ms for Rust, a second for DOP853), so always redone
    with the binary and the peer script of this run."""
    for case in CASES:
        rust, scipy = _ref_paths(ctx, case)
        for argv in (
            _argv(ctx, case, "rosenbrock", REF_RTOL_RUST, 1, rust),
            _argv(ctx, case, "DOP853", REF_RTOL_SCIPY, 1, scipy),
        ):
            done = subprocess.run(argv, capture_output=True, text=True)
            if done.returncode != 0:
                raise RuntimeError(f"reference {' '.join(argv)} failed: {done.stderr[-2000:]}")


def contenders(ctx: Context) -> list[Contender]:
    out = []
    for case in CASES:
        for key, _, solver, _, _ in SOLVES:
            setting = _setting(case, key)
            if solver == "rosenbrock":
                # >= 0.5 s of solving: the CPU clock advances in scheduler ticks (4 ms).
                repeats = 20 if ctx.quick else 2000
            elif solver == "paper":
                repeats = 1
            elif solver == "LSODA":
                repeats = 1 if ctx.quick else 15  # ~30 ms each: a steadier median
            else:
                repeats = 1 if ctx.quick else 5
            path = ctx.work / f"{case}_{key}.json"
            out.append(Contender(
                name=_name(case, key),
                argv=_argv(ctx, case, solver, setting, repeats, path,
                           OUTPUT.get(key, "states-without-energies")),
                out=path,
                hydrobench=(key == "rb"),
                group=case,
                timing="reported",
            ))
    return out


def _load(path: Path) -> dict:
    return json.loads(path.read_text())


def _errors(run: dict, ref: dict) -> dict[str, float]:
    """Max abs errors of p, phi, pa on the common grid, of the peak and of the final state."""
    g, r = run["grid"], ref["grid"]
    n = min(len(g["t_s"]), len(r["t_s"]))
    e = {"n": n, "n_run": len(g["t_s"]), "n_ref": len(r["t_s"])}
    e["dt"] = float(np.max(np.abs(np.subtract(g["t_s"][:n], r["t_s"][:n]))))
    for k, col in (("p", "p_mpa"), ("phi", "phi_rad"), ("pa", "pa_mpa")):
        e[k] = float(np.max(np.abs(np.subtract(g[col][:n], r[col][:n]))))
    e["peak"] = abs(run["peak_pressure_mpa"] - ref["peak_pressure_mpa"])
    fr, ff = run["final"], ref["final"]
    e["final_t"] = abs(fr["t_s"] - ff["t_s"])
    e["final_p"] = abs(fr["p_mpa"] - ff["p_mpa"])
    e["final_phi"] = abs(fr["phi_rad"] - ff["phi_rad"])
    e["final_pa"] = abs(fr["pa_mpa"] - ff["pa_mpa"])
    return e


def _scaled(e: dict) -> float:
    """The scaled error norm of the equal-accuracy comparison."""
    return max(e[k] / scale for k, scale in SCALES.items())


def check(ctx: Context, outs: dict[str, Path]) -> list[str]:
    problems: list[str] = []
    table: dict[str, dict] = {}
    for case in CASES:
        rust_path, scipy_path = _ref_paths(ctx, case)
        rust, scipy = _load(rust_path), _load(scipy_path)
        # The two references: the same model in two languages and two methods.
        e = _errors(scipy, rust)
        p_scale = float(np.max(np.abs(rust["grid"]["p_mpa"])))
        phi_scale = float(np.max(np.abs(rust["grid"]["phi_rad"])))
        agree = {
            "p": e["p"] / p_scale, "phi": e["phi"] / phi_scale,
            "peak": e["peak"] / rust["peak_pressure_mpa"], "final_p": e["final_p"] / p_scale,
        }
        if e["n_run"] != e["n_ref"] or e["dt"] > 1e-9:
            problems.append(f"{case}: reference grids differ ({e['n_run']} vs {e['n_ref']} "
                            f"points, max time difference {e['dt']:.1e} s)")
        for k, v in agree.items():
            if not v <= REF_AGREE:
                problems.append(f"{case}: references disagree in {k}: {v:.2e} relative "
                                f"(Rust rtol {REF_RTOL_RUST:g} vs scipy DOP853 "
                                f"rtol {REF_RTOL_SCIPY:g}, limit {REF_AGREE:g})")
        table[f"{case}:reference"] = {"agree": agree}
        for key, *_ in SOLVES:
            name = _name(case, key)
            if name not in outs:
                problems.append(f"{name}: no output")
                continue
            try:
                e = _errors(_load(outs[name]), rust)
            except (OSError, ValueError, KeyError) as err:
                problems.append(f"{name}: unreadable output {outs[name]}: {err}")
                continue
            table[name] = e
            claim = CLAIMS[key]
            if abs(e["n_run"] - e["n_ref"]) > 1 or e["dt"] > 1e-9:
                problems.append(f"{name}: grid differs from the reference ({e['n_run']} vs "
                                f"{e['n_ref']} points, max time difference {e['dt']:.1e} s)")
            for k, limit in (("p", claim["p"]), ("phi", claim["phi"]), ("pa", claim["pa"]),
                             ("peak", claim["peak"]), ("final_p", claim["p"]),
                             ("final_phi", claim["phi"]), ("final_pa", claim["pa"]),
                             ("final_t", 1e-6)):
                if not e[k] <= limit:
                    problems.append(f"{name}: {k} error {e[k]:.2e} exceeds its claim {limit:.0e}")
        # More output is the same solve: the same states on the grid, bit for bit.
        states = _name(case, "rb")
        for more in (_name(case, "rb_energies"), _name(case, "rb_full")):
            if more in table and states in table:
                if _load(outs[more])["grid"] != _load(outs[states])["grid"]:
                    problems.append(f"{more}: its grid differs from {states}'s (what is "
                                    "recorded must not change the solve)")
        hb = table.get(_name(case, "rb"))
        for key, _, _, _, equal in SOLVES:
            name = _name(case, key)
            if not (equal and hb and name in table):
                continue
            peer, ours = _scaled(table[name]), _scaled(hb)
            if not peer <= ours:
                problems.append(
                    f"{name}: not at equal accuracy: scaled error {peer:.2e} > hydrobench's "
                    f"{ours:.2e} (tighten MATCHED)")
    (ctx.work / "errors.json").write_text(json.dumps(table, indent=1))
    return problems


def notes(ctx: Context, medians: dict[str, float]) -> list[str]:
    path = ctx.work / "errors.json"
    table = json.loads(path.read_text()) if path.exists() else {}
    lines = []
    for case in CASES:
        agree = table.get(f"{case}:reference", {}).get("agree", {})
        if agree:
            lines.append(
                f"{case}: references (hydrobench rtol {REF_RTOL_RUST:g}, scipy DOP853 rtol "
                f"{REF_RTOL_SCIPY:g}) agree to {max(agree.values()):.1e} relative")
        hb_name = _name(case, "rb")
        hb = medians.get(hb_name)
        for key, *_ in SOLVES:
            name = _name(case, key)
            e = table.get(name)
            t = medians.get(name)
            if e is None or t is None:
                continue
            ratio = f", {t / hb:.1f}x hydrobench" if hb and name != hb_name else ""
            lines.append(
                f"{name}: {t * 1e3:.3g} ms; error vs reference p {e['p']:.1e} MPa, "
                f"phi {e['phi']:.1e} rad, peak {e['peak']:.1e} MPa, scaled "
                f"{_scaled(e):.1e}{ratio}")
        if hb:
            for key, *_rest, equal in SOLVES:
                name = _name(case, key)
                if equal and name in medians:
                    r = medians[name] / hb
                    verdict = "met" if r >= 100 else "NOT met"
                    lines.append(f"{case}: at equal accuracy {name} takes {r:.1f}x hydrobench "
                                 f"(target 100x: {verdict})")
    return lines

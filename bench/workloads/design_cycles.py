"""Workload 7: `hydrobench design` of V0, P0 and d_ak on the demo's 11 recorded cycles with
the accumulator (issue 28; target: under 60 s on the 2-core machine).

prepare() fits the model's lumped constants (c_visc, E_red) to the recording, as an engineer
would before designing; the contender designs for the least mean peak with an energy share
of at least 0.25 and 200 samples of the fit's uncertainty (the defaults).

No Python tool designs on recorded cycles, so there is no peer. check() verifies that the
design is feasible, lowers the mean peak below the built-in design's on the same cycles and
keeps the share, and that design.toml carries the chosen values.
"""

from __future__ import annotations

import json
import subprocess
import tomllib
from pathlib import Path

from workloads import report_demo
from workloads.common import Context, Contender

TITLE = "Design: V0, P0, d_ak for the least peak on the demo's 11 cycles (200 samples)"


def _with_accumulator(ctx: Context) -> str:
    return next(r for r in report_demo.recordings(ctx) if r.endswith("bench-on.mcap"))


def prepare(ctx: Context) -> None:
    report_demo.prepare(ctx)
    fitted = ctx.work / "design-fitted.toml"
    if not fitted.exists():
        subprocess.run(
            [str(ctx.bin("hydrobench")), "fit", _with_accumulator(ctx), "--free", "c_visc,E_red",
             "--out", str(fitted)],
            check=True,
            capture_output=True,
        )


def contenders(ctx: Context) -> list[Contender]:
    out = ctx.work / "design"
    argv = [str(ctx.bin("hydrobench")), "design", _with_accumulator(ctx),
            "--params", str(ctx.work / "design-fitted.toml"), "--free", "V0,P0,d_ak",
            "--objective", "peak", "--constraint", "energy_share>=0.25", "--out", str(out),
            "--force"]
    return [Contender("hydrobench design", argv, out, hydrobench=True)]


def check(ctx: Context, outs: dict[str, Path]) -> list[str]:
    problems = []
    for name, out in outs.items():
        try:
            d = json.loads((out / "design.json").read_text())
            toml = tomllib.loads((out / "design.toml").read_text())
        except (OSError, ValueError) as e:
            problems.append(f"{name}: {e}")
            continue
        if not d.get("feasible"):
            problems.append(f"{name}: no feasible design")
        peak, base = d["figures"]["peak_mpa"], d["baseline"]["figures"]["peak_mpa"]
        if not peak < base:
            problems.append(f"{name}: mean peak {peak:.3f} MPa, the built-in design's {base:.3f}")
        if d["figures"]["energy_share"] < 0.25 - 1e-3:
            problems.append(f"{name}: energy share {d['figures']['energy_share']:.3f} < 0.25")
        if len(d.get("cycles", [])) != 11:
            problems.append(f"{name}: {len(d.get('cycles', []))} cycles, the demo has 11")
        for key, value in d["chosen"].items():
            if toml.get(key, {}).get("value") != value:
                problems.append(f"{name}: design.toml {key} is not the chosen {value}")
    return problems


def notes(ctx: Context, medians: dict[str, float]) -> list[str]:
    return [f"design of V0, P0, d_ak on 11 cycles: {medians['hydrobench design']:.1f} s (target < 60 s)"]

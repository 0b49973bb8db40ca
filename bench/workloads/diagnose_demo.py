"""Workload 6: the stand's condition from the demo's two recordings (22 cycles), and the
precharge fit the issue names (issue 16 item 6).

Contenders:
- `hydrobench diagnose` of both recordings (target: under 10 s on the 2-core machine), saving a
  baseline so that check() can read what was diagnosed;
- `hydrobench fit --free P0,V0` of the run with the accumulator (target: under 2 s). P0 and V0
  cannot be told apart from runs that never empty the accumulator (docs/diagnose.md), so this
  fit wanders until Levenberg-Marquardt loses patience. It is left out of --quick runs.

No Python tool makes these diagnoses, so there is no peer. check() verifies that both runs were
diagnosed and that the precharge is within 5 % of the twin's 8 MPa.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from workloads import report_demo
from workloads.common import Context, Contender

TITLE = "Diagnose: the demo's 22 cycles -> seals, leakage, precharge, damper (and fit --free P0,V0)"


# The same inputs as the report workload: the demo's two recordings, in this workload's folder.
prepare = report_demo.prepare
recordings = report_demo.recordings


def contenders(ctx: Context) -> list[Contender]:
    hb = str(ctx.bin("hydrobench"))
    base = ctx.work / "baseline.toml"
    out = [
        Contender(
            "hydrobench diagnose",
            [hb, "diagnose", *recordings(ctx), "--save-baseline", str(base)],
            base,
            hydrobench=True,
            group="diagnose",
        )
    ]
    if not ctx.quick:
        fitted = ctx.work / "fitted-p0-v0.toml"
        on = [r for r in recordings(ctx) if r.endswith("bench-on.mcap")]
        out.append(
            Contender(
                "hydrobench fit --free P0,V0",
                [hb, "fit", *on, "--free", "P0,V0", "--out", str(fitted)],
                fitted,
                hydrobench=True,
                group="fit",
            )
        )
    return out


def check(ctx: Context, outs: dict[str, Path]) -> list[str]:
    problems = []
    base = outs.get("hydrobench diagnose")
    if base is None:
        return ["no diagnose output"]
    b = tomllib.loads(base.read_text())
    if len(b.get("runs", [])) != 2:
        problems.append(f"{base}: {len(b.get('runs', []))} runs diagnosed, the demo has 2")
    p0 = [q["estimate"] for q in b.get("quantities", []) if q["key"] == "P0"]
    if len(p0) != 1 or abs(p0[0] - 8e6) > 0.05 * 8e6:
        problems.append(f"{base}: precharge {p0}, the twin's is 8 MPa")
    return problems


def notes(ctx: Context, medians: dict[str, float]) -> list[str]:
    lines = [f"diagnose: {medians['hydrobench diagnose']:.1f} s for 22 cycles (target < 10 s)"]
    if "hydrobench fit --free P0,V0" in medians:
        lines.append(
            f"fit --free P0,V0: {medians['hydrobench fit --free P0,V0']:.1f} s (target < 2 s; "
            "P0 and V0 are not separable from these runs)"
        )
    return lines

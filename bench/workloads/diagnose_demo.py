"""Workload 6: the stand's condition from the demo's two recordings (22 cycles), and the
precharge fit the issue names (issue 16 item 6).

Contenders:
- `hydrobench diagnose` of both recordings (target: under 10 s on the 2-core machine), saving a
  baseline so that check() can read what was diagnosed;
- `hydrobench fit --free P0,V0` of the run with the accumulator (target: a verdict under 2 s).
  P0 and V0 cannot be told apart from runs that never empty the accumulator (docs/diagnose.md):
  the fit stops on its first Jacobian with exit 3 and the combination V0 P0^(1/K) (its --json
  output is the contender's answer);
- `hydrobench fit --free P0,V0` of a recording of the paper's model whose accumulator empties
  (`hydrobench-acquire sim --plant model`, P0 = 11.3 MPa; the fit starts from P0 = 11.0 MPa,
  V0 = 11 L): both estimated.
The two fits are left out of --quick runs.

No Python tool makes these diagnoses, so there is no peer. check() verifies that both runs were
diagnosed and that the precharge is within 5 % of the twin's 8 MPa, that the first fit's verdict
is "not identifiable" with V0 P0^(1/K), and that the second finds P0 within 1 % of 11.3 MPa.
"""

from __future__ import annotations

import json
import subprocess
import tomllib
from pathlib import Path

from workloads import report_demo
from workloads.common import Context, Contender

TITLE = "Diagnose: the demo's 22 cycles -> seals, leakage, precharge, damper (and fit --free P0,V0)"


# The same inputs as the report workload: the demo's two recordings, in this workload's folder.
recordings = report_demo.recordings


def _params(ctx: Context, name: str, values: dict[str, float]) -> Path:
    """The built-in parameter file with `values` set (a line each, same keys)."""
    path = ctx.work / name
    lines = (ctx.repo / "data" / "params" / "lv184a10.toml").read_text().splitlines()
    out = []
    for line in lines:
        key = line.split("=", 1)[0].strip()
        if key in values and "value =" in line:
            head, rest = line.split("value =", 1)
            line = f"{head}value = {values[key]!r}," + rest.split(",", 1)[1]
        out.append(line)
    path.write_text("\n".join(out) + "\n")
    return path


def prepare(ctx: Context) -> None:
    report_demo.prepare(ctx)
    if ctx.quick:
        return
    empties = ctx.work / "model-empties.mcap"
    if not empties.exists():
        truth = _params(ctx, "model-p0-11.3.toml", {"P0": 11.3e6})
        subprocess.run(
            [str(ctx.bin("hydrobench-acquire")), "sim", "--plant", "model", "--params", str(truth),
             "--accumulator", "on", "--out", str(empties)],
            check=True,
            capture_output=True,
        )
    _params(ctx, "start-p0-11.0.toml", {"P0": 11.0e6, "V0": 0.011})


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
        verdict = ctx.work / "fit-p0-v0-verdict.json"
        on = [r for r in recordings(ctx) if r.endswith("bench-on.mcap")]
        # Exit 3 is the verdict "not identifiable" (no parameter file): the shell turns it
        # into 0 for the harness and keeps the --json answer.
        fit = [hb, "fit", *on, "--free", "P0,V0", "--json", "--out", str(ctx.work / "unused.toml")]
        out.append(
            Contender(
                "hydrobench fit --free P0,V0",
                ["sh", "-c", '"$@" > "$0"; test $? -eq 3', str(verdict), *fit],
                verdict,
                hydrobench=True,
                group="fit",
            )
        )
        fitted = ctx.work / "fitted-model-p0-v0.toml"
        out.append(
            Contender(
                "hydrobench fit --free P0,V0 (accumulator empties)",
                [hb, "fit", str(ctx.work / "model-empties.mcap"), "--free", "P0,V0",
                 "--params", str(ctx.work / "start-p0-11.0.toml"), "--out", str(fitted)],
                fitted,
                hydrobench=True,
                group="fit-empties",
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
    verdict = outs.get("hydrobench fit --free P0,V0")
    if verdict is not None:
        v = json.loads(verdict.read_text())
        expression = v.get("not_identifiable", {}).get("combination", {}).get("expression")
        if v.get("verdict") != "not_identifiable" or expression != "V0 * P0^(1/K)":
            problems.append(f"{verdict}: verdict {v.get('verdict')}, combination {expression}")
    fitted = outs.get("hydrobench fit --free P0,V0 (accumulator empties)")
    if fitted is not None:
        p0 = tomllib.loads(fitted.read_text()).get("P0", {}).get("value")
        if p0 is None or abs(p0 - 11.3e6) > 0.01 * 11.3e6:
            problems.append(f"{fitted}: P0 {p0}, the recording's is 11.3 MPa")
    return problems


def notes(ctx: Context, medians: dict[str, float]) -> list[str]:
    lines = [f"diagnose: {medians['hydrobench diagnose']:.1f} s for 22 cycles (target < 10 s)"]
    if "hydrobench fit --free P0,V0" in medians:
        lines.append(
            f"fit --free P0,V0: {medians['hydrobench fit --free P0,V0']:.1f} s to the verdict "
            "(target < 2 s; P0 and V0 are not separable from these runs)"
        )
    name = "hydrobench fit --free P0,V0 (accumulator empties)"
    if name in medians:
        lines.append(f"fit --free P0,V0 of a run that empties the accumulator: {medians[name]:.1f} s")
    return lines

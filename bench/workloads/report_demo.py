"""Workload 4: the demo's 22 cycles (11 without, 11 with the accumulator) -> the full report.

The inputs are the two recordings `hydrobench demo` records on the virtual stand (seed 1); the
contender is `hydrobench report` on them: loading, cycles, Table 1/2, the model replay of every
cycle, the design sweep, every figure and index.html. No Python tool does this job as a whole,
so there is no peer; check() verifies that the report is complete and covers all 22 cycles.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from workloads.common import Context, Contender

TITLE = "Report: the demo's 22 cycles -> PNG figures, index.html, summary.json"
PNG = b"\x89PNG\r\n\x1a\n"


def prepare(ctx: Context) -> None:
    runs = ctx.work / "demo" / "runs"
    if len(list(runs.glob("*.mcap"))) == 2:
        return
    subprocess.run(
        [str(ctx.bin("hydrobench")), "demo", "--out", str(ctx.work / "demo")],
        check=True,
        capture_output=True,
    )


def recordings(ctx: Context) -> list[str]:
    return sorted(str(p) for p in (ctx.work / "demo" / "runs").glob("*.mcap"))


def contenders(ctx: Context) -> list[Contender]:
    out = ctx.work / "report"
    argv = [str(ctx.bin("hydrobench")), "report", *recordings(ctx), "--out", str(out)]
    return [Contender("hydrobench report", argv, out, hydrobench=True)]


def check(ctx: Context, outs: dict[str, Path]) -> list[str]:
    problems = []
    for name, out in outs.items():
        index = out / "index.html"
        if not index.is_file() or b"</html>" not in index.read_bytes():
            problems.append(f"{name}: {index} missing or incomplete")
            continue
        pngs = sorted(out.glob("*.png"))
        html = index.read_text()
        for png in pngs:
            if png.read_bytes()[:8] != PNG:
                problems.append(f"{name}: {png.name} is not a PNG")
        # the report is self-contained: every figure is embedded as a data URI
        embedded = html.count('src="data:image/png;base64,')
        if embedded != len(pngs):
            problems.append(f"{name}: index.html embeds {embedded} figures, {len(pngs)} written")
        if len(pngs) < 5:
            problems.append(f"{name}: only {len(pngs)} figures")
        summary = json.loads((out / "summary.json").read_text())
        cycles = count_cycles(summary)
        if cycles != 22:
            problems.append(f"{name}: summary.json covers {cycles} cycles, the demo has 22")
    return problems


def count_cycles(summary: object) -> int:
    """The per-cycle entries of summary.json (its shape: see reports/src/summary.rs)."""
    cycles = summary.get("cycles", []) if isinstance(summary, dict) else []
    return len({(c.get("run"), c.get("cycle")) for c in cycles})


def notes(ctx: Context, medians: dict[str, float]) -> list[str]:
    seconds = medians["hydrobench report"]
    return [f"{seconds / 22 * 1e3:.0f} ms per cycle of the report (22 cycles)"]

"""Workload 2, Analyse: a one-hour 1 kHz recording of all pressure channels -> cycles,
Table 1, energy figures.

Input: `cargo build --release --examples` builds analyse/examples/bench_recording.rs, which
records 400 bench cycles of 9 s (every cycle its own start spike and oscillation damping)
through the virtual stand into an MCAP file as the recorder writes one: pressures at 1 kHz,
angle and valve at 100 Hz, raw frames plus their decoded JSON, ~8 M frames, 470 MB.
Deterministic (fixed seed). ctx.quick: 5 minutes (33 cycles).

Contenders: `hydrobench analyse REC --by accumulator --json-out OUT` and
bench/peers/analyse_numpy.py (mcap reader + cantools for the attached DBC + numpy/pandas/scipy).
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

from workloads.common import Context, Contender

TITLE = "Analyse: one-hour 1 kHz recording -> cycles, Table 1, energy"
TARGET_RATIO = 100  # issue 27: >= 100x the peer's time
TARGET_SECONDS = 1.0  # issue 27: the one-hour recording in under 1 s

# Per-cycle fields compared, and how: exact values picked from the data (peaks, times) to
# 1e-9 MPa / s; medians, durations alike; integrals (energies) and quantities derived from
# them to 1e-6 relative (the peer sums pairwise, hydrobench in order); the log decrement
# (a log of a ratio of measured swings) to 1e-9.
EXACT = ["t_lift_start_s", "t_lift_end_s", "lift_duration_s", "angle_range_rad",
         "peak_piston_mpa", "t_peak_s", "steady_lift_mpa", "overshoot_mpa", "overshoot_pct",
         "rise_time_s", "peak_accumulator_mpa", "log_decrement", "seal_wear"]
ENERGY = ["pump_energy_kj", "cylinder_energy_kj", "accumulator_stored_kj",
          "accumulator_returned_kj", "accumulator_delivered_kj", "accumulator_share"]
TABLE1 = ["count", "mean", "standard_error", "median", "mode", "standard_deviation",
          "sample_variance", "kurtosis", "skewness", "range", "minimum", "maximum", "sum",
          "confidence_level_95"]
SERIES_ENERGY = ["mean_pump_energy_kj", "mean_accumulator_stored_kj",
                 "mean_accumulator_returned_kj", "mean_accumulator_delivered_kj",
                 "mean_accumulator_share"]


def _recording(ctx: Context) -> Path:
    return ctx.work / ("quick.mcap" if ctx.quick else "hour.mcap")


def prepare(ctx: Context) -> None:
    rec = _recording(ctx)
    if rec.exists():
        return
    seconds = "300" if ctx.quick else "3600"
    tmp = rec.with_suffix(".part")
    subprocess.run([str(ctx.bin("bench_recording")), str(tmp), seconds], check=True)
    tmp.rename(rec)


def contenders(ctx: Context) -> list[Contender]:
    rec = _recording(ctx)
    return [
        Contender(
            name="hydrobench",
            argv=[str(ctx.bin("hydrobench")), "analyse", str(rec), "--by", "accumulator",
                  "--json-out", str(ctx.work / "hydrobench.json")],
            out=ctx.work / "hydrobench.json",
            hydrobench=True,
        ),
        Contender(
            name="mcap+numpy/pandas/scipy",
            argv=[str(ctx.python), str(ctx.repo / "bench" / "peers" / "analyse_numpy.py"),
                  str(rec), str(ctx.work / "peer.json")],
            out=ctx.work / "peer.json",
        ),
    ]


def _differs(a, b, rel: float, absolute: float) -> bool:
    if a is None or b is None or isinstance(a, bool) or isinstance(b, bool):
        return a != b
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return False
    return not math.isclose(a, b, rel_tol=rel, abs_tol=absolute)


def compare(ours: dict, peer: dict) -> list[str]:
    """The differences between two analyses (hydrobench's --json-out layout)."""
    out: list[str] = []
    a = [c for r in ours["runs"] for c in r["cycles"]]
    b = [c for r in peer["runs"] for c in r["cycles"]]
    if len(a) != len(b):
        out.append(f"cycles: hydrobench {len(a)}, peer {len(b)}")
    for x, y in zip(a, b):
        for key in EXACT:
            if _differs(x[key], y[key], 1e-9, 1e-9):
                out.append(f"cycle {x['cycle']} {key}: hydrobench {x[key]!r}, peer {y[key]!r}")
        for key in ENERGY:
            if _differs(x[key], y[key], 1e-6, 1e-12):
                out.append(f"cycle {x['cycle']} {key}: hydrobench {x[key]!r}, peer {y[key]!r}")
    sa = {s["name"]: s for s in ours["series"]}
    sb = {s["name"]: s for s in peer["series"]}
    if sorted(sa) != sorted(sb):
        out.append(f"series: hydrobench {sorted(sa)}, peer {sorted(sb)}")
    for name in sorted(set(sa) & set(sb)):
        x, y = sa[name], sb[name]
        for key in ["cycles", "seal_wear_cycles"]:
            if x[key] != y[key]:
                out.append(f"{name} {key}: hydrobench {x[key]}, peer {y[key]}")
        t1a, t1b = x["table1"] or {}, y["table1"] or {}
        for key in TABLE1:
            if _differs(t1a.get(key), t1b.get(key), 1e-9, 1e-12):
                out.append(f"{name} Table 1 {key}: hydrobench {t1a.get(key)!r}, "
                           f"peer {t1b.get(key)!r}")
        for key in SERIES_ENERGY:
            if _differs(x[key], y[key], 1e-6, 1e-12):
                out.append(f"{name} {key}: hydrobench {x[key]!r}, peer {y[key]!r}")
    if len(out) > 20:
        out = out[:20] + [f"... and {len(out) - 20} more"]
    return out


def check(ctx: Context, outs: dict[str, Path]) -> list[str]:
    ours = json.loads(outs["hydrobench"].read_text())
    peer = json.loads(outs["mcap+numpy/pandas/scipy"].read_text())
    found = compare(ours, peer)
    if not [c for r in ours["runs"] for c in r["cycles"]]:
        found.append("hydrobench found no cycles: the comparison would be empty")
    return found


def notes(ctx: Context, medians: dict[str, float]) -> list[str]:
    rec = _recording(ctx)
    size = rec.stat().st_size / 1e6 if rec.exists() else float("nan")
    lines = [f"input {rec.name}: {size:.0f} MB"]
    if "hydrobench" in medians:
        seconds = medians["hydrobench"]
        lines.append(f"hydrobench: {size / seconds:.0f} MB/s of MCAP")
        if not ctx.quick:
            verdict = "met" if seconds < TARGET_SECONDS else "NOT met"
            lines.append(f"the hour in {seconds:.2f} s (target < {TARGET_SECONDS:g} s: {verdict})")
    return lines

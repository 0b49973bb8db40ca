"""Workload 5, Catalog: N recordings of 11 bench cycles -> the run catalog (Hive-partitioned
Parquet: runs, cycles, decimated samples).

Input: `cargo build --release --examples` builds analyse/examples/bench_runs.rs, which records
N runs of the bench series (11 cycles, ~100 s at 1 kHz each) through the virtual stand,
alternately without and with the accumulator, on three stands, six a day. N is
$HYDROBENCH_CATALOG_RUNS (default 1000, the issue's figure; ctx.quick: 4). Deterministic.

Contenders: `hydrobench catalog RUNS --out LAKE` into an empty LAKE, one file per task on all
cores; bench/peers/catalog_pandas.py (the Analyse peer's mcap + numpy/pandas analysis, one
file per process on all cores, pandas + pyarrow for Parquet).

Check: both LAKEs read with pyarrow.dataset (Hive partitioning): the same recordings (by
SHA-256) in the same partitions, the same cycle counts per run, mean peaks equal to 1e-9.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from workloads.common import Context, Contender

TITLE = "Catalog: N runs of 11 cycles -> Hive-partitioned Parquet (runs, cycles, samples)"


def _n(ctx: Context) -> int:
    return 4 if ctx.quick else int(os.environ.get("HYDROBENCH_CATALOG_RUNS", "1000"))


def _runs(ctx: Context) -> Path:
    return ctx.work / f"runs-{_n(ctx)}"


def prepare(ctx: Context) -> None:
    runs = _runs(ctx)
    stamp = runs / ".complete"
    if stamp.exists():
        return
    subprocess.run([str(ctx.bin("bench_runs")), str(runs), str(_n(ctx))], check=True)
    stamp.write_text("")


def contenders(ctx: Context) -> list[Contender]:
    runs = _runs(ctx)
    return [
        Contender(
            name="hydrobench",
            argv=[str(ctx.bin("hydrobench")), "catalog", str(runs), "--out",
                  str(ctx.work / "lake-hydrobench")],
            out=ctx.work / "lake-hydrobench",
            hydrobench=True,
        ),
        Contender(
            name="mcap+numpy/pandas+pyarrow",
            argv=[str(ctx.python), str(ctx.repo / "bench" / "peers" / "catalog_pandas.py"),
                  str(runs), str(ctx.work / "lake-peer")],
            out=ctx.work / "lake-peer",
        ),
    ]


def _read(lake: Path) -> tuple[dict, dict]:
    """Per SHA-256: (stand, date, cycles) of runs, and (cycles, mean peak) of cycles."""
    import pyarrow.dataset as ds

    def table(name: str):
        return ds.dataset(lake / name, format="parquet", partitioning="hive").to_table()

    runs = table("runs").to_pylist()
    cycles = table("cycles")
    grouped = cycles.group_by("sha256").aggregate(
        [("peak_piston_mpa", "count"), ("peak_piston_mpa", "mean")]).to_pylist()
    return (
        {r["sha256"]: (str(r["stand"]), str(r["date"]), r["cycles"]) for r in runs},
        {g["sha256"]: (g["peak_piston_mpa_count"], g["peak_piston_mpa_mean"]) for g in grouped},
    )


def check(ctx: Context, outs: dict[str, Path]) -> list[str]:
    ours_runs, ours_cycles = _read(outs["hydrobench"])
    peer_runs, peer_cycles = _read(outs["mcap+numpy/pandas+pyarrow"])
    found: list[str] = []
    if len(ours_runs) != _n(ctx):
        found.append(f"hydrobench catalogued {len(ours_runs)} runs of {_n(ctx)}")
    if ours_runs != peer_runs:
        diff = sorted(set(ours_runs.items()) ^ set(peer_runs.items()))[:5]
        found.append(f"runs differ (stand, date, cycles): {diff}")
    for sha, (n, mean) in sorted(ours_cycles.items()):
        other = peer_cycles.get(sha)
        if other is None or other[0] != n or abs(other[1] - mean) > 1e-9 * abs(mean):
            found.append(f"{sha[:12]}: hydrobench {n} cycles, mean peak {mean}; peer {other}")
    if not ours_cycles:
        found.append("hydrobench found no cycles: the comparison would be empty")
    return found[:20]


def notes(ctx: Context, medians: dict[str, float]) -> list[str]:
    runs = sorted(_runs(ctx).glob("*.mcap"))
    size = sum(f.stat().st_size for f in runs) / 1e6
    lines = [f"input: {len(runs)} recordings of 11 cycles, {size:.0f} MB"]
    for name, seconds in medians.items():
        lines.append(f"{name}: {len(runs) / seconds:.1f} files/s, {size / seconds:.0f} MB/s")
    return lines

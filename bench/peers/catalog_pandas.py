"""The Python peer of the Catalog benchmark: a folder of recordings -> a Hive-partitioned
Parquet catalog (runs, cycles, decimated samples) in the layout `hydrobench catalog` writes.

    python catalog_pandas.py RUNS_DIR LAKE

What an engineer would write around the Analyse peer (analyse_numpy.py: the mcap reader,
cantools, numpy/pandas/scipy): one recording per process on every core (multiprocessing),
SHA-256 of each file, one Parquet part per recording and table written by pandas through
pyarrow under runs|cycles|samples/stand=S/date=YYYY-MM-DD/<sha256>.parquet. Not incremental
(the benchmark catalogs into an empty LAKE), no failed-file rows (the inputs are all sound).
"""

from __future__ import annotations

import hashlib
import os
import sys
from datetime import datetime, timezone
from multiprocessing import Pool
from pathlib import Path

import numpy as np
import pandas as pd

import analyse_numpy as an

REPO = Path(__file__).resolve().parents[2]
E = an.energy_params(REPO / "data" / "params" / "lv184a10.toml")
SAMPLES_HZ = 20.0


def part(lake: Path, table: str, stand: str, date: str, sha: str) -> Path:
    p = lake / table / f"stand={stand}" / f"date={date}" / f"{sha}.parquet"
    p.parent.mkdir(parents=True, exist_ok=True)
    return p


def one(args: tuple[Path, Path]) -> str:
    path, lake = args
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    trace, run = an.load(path)
    cs = an.cycles(trace, E)
    stand = run.get("stand", "unknown")
    started = run.get("started_unix_ns")
    date = (datetime.fromtimestamp(int(started) / 1e9, tz=timezone.utc).strftime("%Y-%m-%d")
            if started else "1970-01-01")
    row = {"sha256": sha, "path": str(path.resolve()), "status": "ok",
           "accumulator": run.get("accumulator"), "operator": run.get("operator"),
           "started_unix_ns": int(started) if started else None, "cycles": len(cs)}
    t1 = an.descriptive([c["peak_piston_mpa"] for c in cs]) if len(cs) > 1 else {}
    for k, v in t1.items():
        if k != "count":
            row[f"peak_{k}"] = v
    df = pd.DataFrame(cs)
    for k in ["pump_energy_kj", "cylinder_energy_kj", "accumulator_delivered_kj"]:
        row[k] = float(df[k].sum()) if k in df else None
    # typed columns: a statistic that is None in one run (no value repeats, so no mode)
    # must still be a double, or the dataset's files disagree on its type
    numbers = {k: "float64" for k in row if k.startswith("peak_") or k.endswith("_kj")}
    pd.DataFrame([row]).astype(numbers).to_parquet(part(lake, "runs", stand, date, sha), index=False)
    if cs:
        # a quantity no cycle of this run has (None throughout) is still a double
        for c in df.columns:
            if df[c].isna().all():
                df[c] = df[c].astype("float64")
        df.insert(0, "sha256", sha)
        df.to_parquet(part(lake, "cycles", stand, date, sha), index=False)
    t = trace["t_s"]
    step = max(1, round(1.0 / (SAMPLES_HZ * float(np.median(np.diff(t)))))) if len(t) > 1 else 1
    samples = pd.DataFrame({k: np.asarray(v)[::step] for k, v in trace.items()})
    samples.insert(0, "sha256", sha)
    samples.to_parquet(part(lake, "samples", stand, date, sha), index=False)
    return sha


def main() -> int:
    runs, lake = Path(sys.argv[1]), Path(sys.argv[2])
    files = sorted(runs.glob("*.mcap"))
    with Pool(os.cpu_count()) as pool:
        done = pool.map(one, [(f, lake) for f in files], chunksize=1)
    print(f"{len(done)} recordings catalogued into {lake}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

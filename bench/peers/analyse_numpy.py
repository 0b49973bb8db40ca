"""The Python peer of the Analyse benchmark: recording -> cycles, Table 1, energy figures.

    python analyse_numpy.py REC.mcap OUT.json

What an engineer without hydrobench would write: the `mcap` package reads the recording,
cantools reads the recording's own attached DBC (stand.dbc) for the signal layouts, numpy
decodes the raw CAN frames of all messages at once, pandas/numpy/scipy do the rest. The
definitions are those of hydrobench's analyse crate (analyse/src/load.rs, cycles.rs,
stats.rs), restated here:

- rows = the samples of p_piston_mpa in time order; t_s = (t_ns - t0) / 1e9, t0 = the run
  metadata's start_ns, else the earliest frame; every other column holds its latest sample at
  or before the row (NaN when that sample is flagged or older than 0.5 s).
- flagged samples (J1939 error / not available markers, outside stand.toml's valid range,
  signal beyond the frame) are NaN.
- phases from the valve command with hysteresis (on 10 %, off 5 %), lift/lower phases
  shorter than 0.5 s are hold, short holds between equal phases are closed; cycle k = k-th
  lift, its peak over the lift and a 2 s stop window, per-cycle energies by the trapezoid rule.
- Table 1 = Excel's Descriptive Statistics (SKEW, KURT, confidence level t(0.975, n-1) SE).

The JSON written has the layout of `hydrobench analyse --json-out` for what it computes.
"""

from __future__ import annotations

import io
import json
import math
import sys
import tomllib
from pathlib import Path

import cantools
import numpy as np
import pandas as pd
from mcap.reader import NonSeekingReader, make_reader
from scipy import stats

RAW_ENCODING = "hydrobench-can-frame"
# Roles the analysis uses, by trace column (stand.toml's roles.<key>).
ROLES = {
    "p_piston_mpa": "p_piston",
    "p_accumulator_mpa": "p_accumulator",
    "phi_rad": "phi",
    "valve_pct": "valve",
}
# stand.toml unit -> trace column unit factor (acquire/can/src/stand.rs).
TO_COLUMN = {"MPa": 1.0, "bar": 0.1, "kPa": 1e-3, "Pa": 1e-6, "rad": 1.0,
             "deg": math.pi / 180.0, "%": 1.0, "degC": 1.0}
STALE_NS = int(0.5 * 1e9)
# cycles.rs CycleOptions::default()
VALVE_ON, VALVE_OFF = 10.0, 5.0
RATE_WINDOW_S = 0.1
MIN_PHASE_S = 0.5
STOP_WINDOW_S = 2.0
STEADY_FROM, STEADY_TO = 0.25, 0.75
MIN_AMPLITUDE_MPA = 0.05
SEAL_WEAR_DECREMENT = 0.533
HOLD, LIFT, LOWER = 0, 1, 2


def read(path: Path):
    """Raw frames (log time, message bytes), attachments and metadata of a recording."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        attachments = {a.name: a.data for a in reader.iter_attachments()}
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        topics = [c.topic for c in summary.channels.values()
                  if c.message_encoding == RAW_ENCODING]
        f.seek(0)
        times, datas = [], []
        # In file order: the seeking reader queues every message of the file before the
        # first one without log-time order, and sorts through a heap with it.
        for _, _, m in NonSeekingReader(f).iter_messages(topics=topics, log_time_order=False):
            times.append(m.log_time)
            datas.append(m.data)
    return np.array(times, dtype=np.uint64), datas, attachments, metadata


def frames_table(datas: list[bytes]):
    """id, flags, len and the first 8 payload bytes of every raw frame (RAW_LAYOUT)."""
    lengths = np.fromiter(map(len, datas), dtype=np.int64, count=len(datas))
    blob = np.frombuffer(b"".join(datas) + bytes(16), dtype=np.uint8)
    start = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    # 16 bytes from each frame's start: the 8-byte header and up to 8 payload bytes.
    rows = np.lib.stride_tricks.sliding_window_view(blob, 16)[start]
    ids = rows[:, :4].copy().view("<u4").ravel()
    flags, dlen = rows[:, 4], rows[:, 5].astype(np.int64)
    payload = rows[:, 8:]
    # Bytes past the frame's payload are the next frame's: zero, as in a decoded frame.
    payload = np.where(np.arange(8) < np.minimum(dlen, lengths - 8)[:, None], payload, 0)
    return ids, flags, dlen, payload.astype(np.uint8)


def extract(payload, dlen, sig):
    """Raw bits of a signal, and whether it fits in the frame (acquire/can/src/decode/)."""
    start, size = sig.start, sig.length
    mask = np.uint64((1 << size) - 1)
    if sig.byte_order == "little_endian":
        word = payload.copy().view("<u8").ravel()
        fits = (start + size - 1) // 8 < dlen
        return (word >> np.uint64(start)) & mask, fits
    # Motorola: start is the MSB in DBC sawtooth numbering.
    byte, bit = divmod(start, 8)
    last_byte = byte + -(-max(size - 1 - bit, 0) // 8)  # ceil
    msb = byte * 8 + (7 - bit)
    lsb = msb + size - 1
    word = payload.copy().view(">u8").ravel()
    return (word >> np.uint64(63 - lsb)) & mask, last_byte < dlen


def column(times, ids, flags, dlen, payload, db, role):
    """(t_ns, value) of one role, NaN where flagged, in time order (stable)."""
    msg = db.get_message_by_name(role["message"])
    sig = msg.get_signal_by_name(role["signal"])
    extended = (flags & 1) != 0
    data = (flags & (2 | 32)) == 0  # not remote, not an error frame
    rows = np.flatnonzero(data & (ids == (msg.frame_id & 0x1FFFFFFF))
                          & (extended == msg.is_extended_frame))
    raw, fits = extract(payload[rows], dlen[rows], sig)
    n = raw.astype(np.float64)
    if sig.is_signed:
        shift = np.uint64(64 - sig.length)
        n = ((raw << shift).view(np.int64) >> np.int64(64 - sig.length)).astype(np.float64)
    value = (n * sig.scale + sig.offset) * TO_COLUMN[role["unit"]]
    bad = ~fits | ~np.isfinite(value)
    if not sig.is_signed and sig.length in (8, 16, 24, 32):
        top = raw >> np.uint64(sig.length - 8)
        bad |= (top == 0xFE) | (top == 0xFF)
    elif not sig.is_signed and sig.length == 2:
        bad |= (raw == 2) | (raw == 3)
    lo, hi = role["valid"]
    bad |= (value < lo - 1e-9 * max(abs(lo), 1.0)) | (value > hi + 1e-9 * max(abs(hi), 1.0))
    value = np.where(bad, np.nan, value)
    t = times[rows]
    order = np.argsort(t, kind="stable")
    return t[order], value[order]


def load(path: Path):
    """The trace: t_s and the role columns on the rows of p_piston_mpa."""
    times, datas, attachments, metadata = read(path)
    db = cantools.database.load_string(attachments["stand.dbc"].decode(), "dbc", strict=False)
    stand = tomllib.load(io.BytesIO(attachments["stand.toml"]))
    ids, flags, dlen, payload = frames_table(datas)
    cols = {c: column(times, ids, flags, dlen, payload, db, stand["roles"][key])
            for c, key in ROLES.items()}
    run = metadata.get("run", {})
    t0 = int(run["start_ns"]) if "start_ns" in run else int(times.min())
    base_t, base_v = cols["p_piston_mpa"]
    # the difference in integers: a Unix time in ns as a float keeps only 256 ns
    trace = {"t_s": (base_t.astype(np.int64) - np.int64(t0)).astype(np.float64) / 1e9,
             "p_piston_mpa": base_v}
    for c, (t, v) in cols.items():
        if c == "p_piston_mpa":
            continue
        j = np.searchsorted(t, base_t, side="right") - 1
        ok = j >= 0
        jj = np.maximum(j, 0)
        fresh = ok & (base_t - t[jj] <= STALE_NS)
        trace[c] = np.where(fresh, v[jj], np.nan)
    return trace, run


def hysteresis(s):
    """Phase per row (cycles.rs `hysteresis`), vectorised: above +on is lift, below -on is
    lowering, |s| < off is hold; in off..on a lift stays a lift (else hold), in -on..-off a
    lowering stays a lowering; NaN keeps the phase."""
    cat = pd.Series(np.select(
        [np.isnan(s), s > VALVE_ON, s < -VALVE_ON, s >= VALVE_OFF, s <= -VALVE_OFF],
        [np.nan, LIFT, LOWER, 10.0, 20.0], HOLD), dtype="float64")
    # The last category before each row that is not a "keep" band (10 lift band, 20 lowering
    # band) decides whether the band keeps the phase.
    before_lift_band = cat.where(cat != 10.0).ffill().fillna(HOLD)
    before_lower_band = cat.where(cat != 20.0).ffill().fillna(HOLD)
    phase = cat.copy()
    in_lift_band = cat == 10.0
    in_lower_band = cat == 20.0
    phase[in_lift_band] = np.where(before_lift_band[in_lift_band] == LIFT, LIFT, HOLD)
    phase[in_lower_band] = np.where(before_lower_band[in_lower_band] == LOWER, LOWER, HOLD)
    return phase.ffill().fillna(HOLD).to_numpy().astype(np.int8)


def segments(t, phase):
    """[phase, start, end) runs, short phases held, short holds closed (cycles.rs)."""
    cut = np.flatnonzero(phase[1:] != phase[:-1]) + 1
    starts = np.concatenate(([0], cut))
    ends = np.concatenate((cut, [len(phase)]))
    segs = [[int(phase[a]), int(a), int(b)] for a, b in zip(starts, ends)]
    dur = lambda s: t[s[2] - 1] - t[s[1]]

    def merge(segs):
        out = []
        for s in segs:
            if out and out[-1][0] == s[0]:
                out[-1][2] = s[2]
            else:
                out.append(s)
        return out

    for s in segs:
        if s[0] != HOLD and dur(s) < MIN_PHASE_S:
            s[0] = HOLD
    segs = merge(segs)
    for i in range(1, len(segs) - 1):
        if segs[i][0] == HOLD and segs[i - 1][0] == segs[i + 1][0] and dur(segs[i]) < MIN_PHASE_S:
            segs[i][0] = segs[i - 1][0]
    return merge(segs)


def boom_rate(t, phi, window):
    """Centred difference over `window` (cycles.rs `boom_rate`)."""
    n = len(t)
    i = np.arange(n)
    lo = np.minimum(np.searchsorted(t, t - window / 2, side="left"), i)
    hi = np.maximum(np.searchsorted(t, t + window / 2, side="right") - 1, i)
    narrow = hi <= lo
    a = np.where(narrow, np.maximum(i - 1, 0), lo)
    b = np.where(narrow, np.minimum(i + 1, n - 1), hi)
    dt = t[b] - t[a]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(dt > 0, (phi[b] - phi[a]) / np.where(dt > 0, dt, 1.0), 0.0)


def log_decrement(p):
    """ln(H_1/H_m)/(m-1) of the peak-to-peak swings after a stop, from the largest swing on;
    turning points with a hysteresis of 2 MIN_AMPLITUDE_MPA (cycles.rs)."""
    h = 2 * MIN_AMPLITUDE_MPA
    swings, hi, lo, last_max, rising = [], -math.inf, math.inf, None, None
    for x in p[~np.isnan(p)].tolist():
        hi, lo = max(hi, x), min(lo, x)
        if rising is None:
            if x > lo + h:
                rising, hi = True, x
            elif x < hi - h:
                rising, lo = False, x
        elif rising:
            if x < hi - h:
                last_max, rising, lo = hi, False, x
        elif x > lo + h:
            if last_max is not None:
                swings.append(last_max - lo)
                last_max = None
            rising, hi = True, x
    if not swings:
        return None
    kept = swings[int(np.argmax(swings)):]
    if len(kept) < 2:
        return None
    return math.log(kept[0] / kept[-1]) / (len(kept) - 1)


def integrate(t, f):
    """Trapezoid rule, a step with a NaN end counts 0."""
    step = 0.5 * (f[:-1] + f[1:]) * np.diff(t)
    return float(np.where(np.isnan(step), 0.0, step).sum())


def energy_params(repo_params: Path):
    """EnergyParams::from_params of the built-in LV-184A-10 parameters (SI)."""
    p = {k: v["value"] for k, v in tomllib.loads(repo_params.read_text()).items()
         if isinstance(v, dict) and "value" in v}
    return {"pump_flow": p["q_n"] * p["n_n"], "p0": p["P0"], "v0": p["V0"], "k": p["K"],
            "e_liq": p["E_liq"], "area": math.pi * p["d_c"] * p["d_c"] / 4.0,
            "l": p["l"], "b1": p["b1"], "gamma": p["gamma"]}


def accumulator_energy(p_a, e):
    """Polytropic gas plus compressed oil, relative to P0 [J] (model/src/physics.rs)."""
    if not p_a > e["p0"]:
        return 0.0 if p_a <= e["p0"] else float("nan")
    k, p0, v0 = e["k"], e["p0"], e["v0"]
    gas = (p_a * v0 * (p0 / p_a) ** (1.0 / k) - p0 * v0) / (k - 1.0)
    x = 2.0 - 1.0 / k
    oil = v0 / e["e_liq"] * ((p_a * p_a - p0 * p0) / 2.0
                             - p0 ** (1.0 / k) * (p_a ** x - p0 ** x) / x)
    return gas + oil


def accumulator_delivered(p_mpa, pa_mpa, e):
    """Energy the accumulator delivered into the line [J]: sum of p C(P_A) (-dP_A) over the
    sampled steps at their midpoints, C from the denominator of the paper's eq. (3):
    V0 [1 - r + E_liq/(K P_A) r] / E_liq, r = (P0/P_A)^(1/K) (1 below P0)."""
    pm = 0.5 * (p_mpa[:-1] + p_mpa[1:]) * 1e6
    qm = 0.5 * (pa_mpa[:-1] + pa_mpa[1:]) * 1e6
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(qm <= e["p0"], 1.0, (e["p0"] / qm) ** (1.0 / e["k"]))
        c = e["v0"] * (1.0 - r + e["e_liq"] / (e["k"] * qm) * r) / e["e_liq"]
        step = pm * c * -np.diff(pa_mpa) * 1e6
    return float(np.where(np.isnan(step), 0.0, step).sum())


def cycles(tr, e):
    t, p, phi = tr["t_s"], tr["p_piston_mpa"], tr["phi_rad"]
    pa, valve = tr["p_accumulator_mpa"], tr["valve_pct"]
    segs = segments(t, hysteresis(valve))
    rate = boom_rate(t, phi, RATE_WINDOW_S)
    g = e["gamma"] + phi
    s_len = np.sqrt(e["l"] ** 2 + e["b1"] ** 2 - 2.0 * e["l"] * e["b1"] * np.cos(g))
    arm = e["l"] * (e["b1"] * np.sin(g) / s_len)
    cyl_power = p * 1e6 * (e["area"] * arm * rate)
    pump_power = p * 1e6 * e["pump_flow"] * np.clip(valve / 100.0, 0.0, 1.0)
    u = lambda v: accumulator_energy(v * 1e6, e)
    out, prev_lift_end = [], 0
    for si, (phase, a, b) in enumerate(segs):
        if phase != LIFT:
            continue
        next_move = next((s[1] for s in segs[si + 1:] if s[0] != HOLD), len(t))
        after = t[b:next_move] - t[b - 1] <= STOP_WINDOW_S
        w_end = b + (int(np.argmin(after)) if not after.all() else len(after))
        ipk = int(np.nanargmax(p[a:w_end]))
        peak = float(p[a + ipk])
        n = b - a
        lo = a + min(int(n * STEADY_FROM), n - 1)
        hi = min(max(a + int(n * STEADY_TO), lo + 1), b)
        steady = float(np.nanmedian(p[lo:hi]))
        rise = None
        if steady - p[a] > MIN_AMPLITUDE_MPA:
            seg = p[a:b]
            i10 = np.flatnonzero(seg >= p[a] + 0.1 * (steady - p[a]))
            if len(i10):
                i90 = np.flatnonzero(seg[i10[0]:] >= p[a] + 0.9 * (steady - p[a]))
                if len(i90):
                    rise = float(t[a + i10[0] + i90[0]] - t[a + i10[0]])
        dec = log_decrement(p[b:w_end])
        cyl_j = integrate(t[a:b], cyl_power[a:b])
        lowering = [s for s in segs[:si] if s[0] == LOWER and s[1] >= prev_lift_end]
        c0 = lowering[0][1] if lowering else a
        stored = ((u(pa[lowering[-1][2] - 1]) - u(pa[lowering[0][1]])) / 1e3
                  if lowering else None)
        returned = (u(pa[a]) - u(pa[b - 1])) / 1e3
        delivered = accumulator_delivered(p[a:b], pa[a:b], e) / 1e3
        prev_lift_end = b
        out.append({
            "cycle": len(out) + 1,
            "t_lift_start_s": float(t[a]),
            "t_lift_end_s": float(t[b - 1]),
            "lift_duration_s": float(t[b - 1] - t[a]),
            "angle_range_rad": float(np.nanmax(phi[a:b]) - np.nanmin(phi[a:b])),
            "peak_piston_mpa": peak,
            "t_peak_s": float(t[a + ipk]),
            "steady_lift_mpa": steady,
            "overshoot_mpa": peak - steady,
            "overshoot_pct": (peak - steady) / steady * 100.0,
            "rise_time_s": rise,
            "peak_accumulator_mpa": float(np.nanmax(pa[c0:b])),
            "log_decrement": dec,
            "seal_wear": dec is not None and dec <= SEAL_WEAR_DECREMENT,
            "pump_energy_kj": integrate(t[a:b], pump_power[a:b]) / 1e3,
            "cylinder_energy_kj": cyl_j / 1e3,
            "accumulator_stored_kj": stored,
            "accumulator_returned_kj": returned,
            "accumulator_delivered_kj": delivered,
            "accumulator_share": delivered * 1e3 / cyl_j if abs(cyl_j) > 0 else None,
        })
    return out


def excel_mode(x):
    """Excel MODE: most frequent value, the first in data order on a tie; None if none repeats."""
    counts = pd.Series(x).value_counts(sort=False)
    return float(counts.idxmax()) if counts.max() > 1 else None


def descriptive(x):
    """Excel's Descriptive Statistics (Table 1)."""
    x = np.asarray(x, dtype=np.float64)
    n = len(x)
    sd = float(np.std(x, ddof=1))
    se = sd / math.sqrt(n)
    return {
        "count": n,
        "mean": float(np.mean(x)),
        "standard_error": se,
        "median": float(np.median(x)),
        "mode": excel_mode(x),
        "standard_deviation": sd,
        "sample_variance": float(np.var(x, ddof=1)),
        "kurtosis": float(stats.kurtosis(x, fisher=True, bias=False)),
        "skewness": float(stats.skew(x, bias=False)),
        "range": float(x.max() - x.min()),
        "minimum": float(x.min()),
        "maximum": float(x.max()),
        "sum": float(x.sum()),
        "confidence_level_95": float(stats.t.ppf(0.975, n - 1) * se),
    }


def main() -> int:
    rec, out = Path(sys.argv[1]), Path(sys.argv[2])
    repo = Path(__file__).resolve().parents[2]
    e = energy_params(repo / "data" / "params" / "lv184a10.toml")
    trace, run = load(rec)
    cs = cycles(trace, e)
    df = pd.DataFrame(cs)
    mean = lambda c: float(df[c].dropna().mean()) if df[c].notna().any() else None
    series = {
        "name": f"accumulator={run.get('accumulator', '?')}",
        "runs": 1,
        "cycles": len(cs),
        "table1": descriptive(df["peak_piston_mpa"]) if cs else None,
        "mean_pump_energy_kj": mean("pump_energy_kj"),
        "mean_accumulator_stored_kj": mean("accumulator_stored_kj"),
        "mean_accumulator_returned_kj": mean("accumulator_returned_kj"),
        "mean_accumulator_delivered_kj": mean("accumulator_delivered_kj"),
        "mean_accumulator_share": mean("accumulator_share"),
        "seal_wear_cycles": int(df["seal_wear"].sum()),
    }
    result = {"runs": [{"name": str(rec), "rows": len(trace["t_s"]), "cycles": cs}],
              "series": [series]}
    out.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

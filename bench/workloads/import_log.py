"""Workload 1, import: a candump -l log of the stand's DBC traffic -> decoded MCAP.

Input: `hydrobench-acquire sim --seed 1 --start 1700000000 --candump` (the virtual stand: the
model's bench series sent as the DBC's messages at their rates, about 2,200 frames/s, noise
and quantisation as a real stand), cut to exactly 10,000,000 lines (1.26 h of traffic;
--quick: 200,000). Both contenders read the log and write the same recording: one raw
frame per message on /can/can0, one decoded JSON message per frame on /decoded/<Message>
(role signals in their column unit, J1939 and range flags), run/acquisition metadata and
the stand files as attachments, zstd chunks every 500 ms of frame time.

- hydrobench: `hydrobench-acquire import IN --out OUT.mcap` (one thread: the log is a file).
- python-can+cantools+mcap: bench/peers/import_can.py (can.CanutilsLogReader, cantools
  decoding with data/stand.dbc and data/stand.toml's roles, the `mcap` writer).

check() reads both files with the Python `mcap` reader: same topics, schemas, channel
metadata and message counts per topic, the same acquisition counters (frames per id,
values per status), and the same messages: raw frames byte for byte, decoded objects with
equal keys, equal flags, integers equal and floats within 1e-9 relative. Up to 2 M frames
every message is compared; above, the messages of every STRIDE-th chunk of hydrobench's
file (a deterministic sample, ~2 % of the messages at 10 M frames, ~30 s) plus the full counts.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

from workloads.common import Context, Contender

TITLE = "import: candump log of 10 M frames (1.26 h of stand traffic) -> decoded MCAP"
TARGET_RATIO = 100  # issue 27: >= 100x the peer's time
TARGET_FRAMES_PER_S = 3_000_000  # issue 27: >= 3 M frames/s of wall time on 2 cores

FRAMES = 10_000_000
QUICK_FRAMES = 200_000
FRAMES_PER_CYCLE = 25_203  # one bench cycle of `sim` (11.4 s at ~2,200 frames/s)
FULL_COMPARE_FRAMES = 2_000_000
SAMPLED_CHUNKS = 400  # chunks compared when the log is larger than FULL_COMPARE_FRAMES
REL_TOL = 1e-9
PEER = "python-can+cantools+mcap"
# 1 Mbit/s classic CAN, 8-byte data frames, 11-bit ids: 111 bits + 3 bits interframe space
# -> ~9,000 frames/s without stuff bits; ~7,400 frames/s with worst-case bit stuffing.
BUS_FRAMES_PER_S = 9_000
BUS_FRAMES_PER_S_STUFFED = 7_400


def _frames(ctx: Context) -> int:
    return QUICK_FRAMES if ctx.quick else FRAMES


def _log(ctx: Context) -> Path:
    return ctx.work / f"stand-{_frames(ctx)}.log"


def _count_lines(path: Path) -> int:
    n = 0
    with open(path, "rb") as f:
        while block := f.read(1 << 24):
            n += block.count(b"\n")
    return n


def prepare(ctx: Context) -> None:
    log = _log(ctx)
    frames = _frames(ctx)
    if log.exists() and _count_lines(log) == frames:
        return
    cycles = frames // FRAMES_PER_CYCLE + 2
    full = ctx.work / "sim-full.log"
    while True:
        subprocess.run(
            [str(ctx.bin("hydrobench-acquire")), "sim", "--cycles", str(cycles), "--seed", "1",
             "--start", "1700000000", "--candump", str(full), "--force"],
            check=True, capture_output=True,
        )
        if _count_lines(full) >= frames:
            break
        cycles *= 2
    with open(full, "rb") as src, open(log, "wb") as dst:
        for k, line in enumerate(src):
            if k == frames:
                break
            dst.write(line)
    full.unlink()


def contenders(ctx: Context) -> list[Contender]:
    log = _log(ctx)
    return [
        Contender(
            name="hydrobench",
            argv=[str(ctx.bin("hydrobench-acquire")), "import", str(log),
                  "--out", str(ctx.work / "hydrobench.mcap"), "--force"],
            out=ctx.work / "hydrobench.mcap",
            hydrobench=True,
        ),
        Contender(
            name=PEER,
            argv=[str(ctx.python), str(ctx.repo / "bench/peers/import_can.py"), str(log),
                  str(ctx.repo / "data/stand.dbc"), str(ctx.repo / "data/stand.toml"),
                  str(ctx.work / "peer.mcap")],
            out=ctx.work / "peer.mcap",
        ),
    ]


def _same_value(a, b) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if float(a).is_integer() and float(b).is_integer():
            return float(a) == float(b)
        return math.isclose(a, b, rel_tol=REL_TOL, abs_tol=0.0)
    return a == b


def _compare_message(topic: str, t: int, a: bytes, b: bytes) -> str | None:
    if not topic.startswith("/decoded/"):
        if a != b:
            return f"{topic} at {t} ns: bytes {a.hex()} vs {b.hex()}"
        return None
    x, y = json.loads(a), json.loads(b)
    if set(x) != set(y):
        return f"{topic} at {t} ns: keys {sorted(x)} vs {sorted(y)}"
    for k in x:
        if k == "invalid":
            if x[k] != y[k]:
                return f"{topic} at {t} ns: invalid {x[k]} vs {y[k]}"
        elif (x[k] is None) != (y[k] is None) or (
            x[k] is not None and not _same_value(x[k], y[k])
        ):
            return f"{topic} at {t} ns: {k} = {x[k]!r} vs {y[k]!r}"
    return None


def _messages(reader, start: int, end: int) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = {}
    for _, channel, message in reader.iter_messages(start_time=start, end_time=end, log_time_order=False):
        out.setdefault(channel.topic, []).append((message.log_time, message.data))
    return out


def check(ctx: Context, outs: dict[str, Path]) -> list[str]:
    from mcap.reader import make_reader

    problems: list[str] = []
    ours_path, peer_path = outs["hydrobench"], outs[PEER]
    with open(ours_path, "rb") as fa, open(peer_path, "rb") as fb:
        ra, rb = make_reader(fa), make_reader(fb)
        sa, sb = ra.get_summary(), rb.get_summary()
        if sa is None or sb is None:
            return [f"no summary in {ours_path if sa is None else peer_path}"]

        def channels(s):
            return {
                c.topic: (
                    c.message_encoding,
                    dict(c.metadata),
                    s.schemas[c.schema_id].name if c.schema_id else "",
                    s.schemas[c.schema_id].encoding if c.schema_id else "",
                    s.schemas[c.schema_id].data if c.schema_id else b"",
                )
                for c in s.channels.values()
            }

        ca, cb = channels(sa), channels(sb)
        if set(ca) != set(cb):
            problems.append(f"topics differ: {sorted(set(ca) ^ set(cb))}")
        for topic in sorted(set(ca) & set(cb)):
            if ca[topic] != cb[topic]:
                problems.append(f"{topic}: channel or schema differs: {ca[topic]} vs {cb[topic]}")

        def counts(s):
            return {
                s.channels[cid].topic: n
                for cid, n in s.statistics.channel_message_counts.items()
                if n
            }

        na, nb = counts(sa), counts(sb)
        if na != nb:
            problems.append(f"messages per topic differ: {na} vs {nb}")
        frames = sum(n for t, n in na.items() if t.startswith("/can/"))
        if frames != _frames(ctx):
            problems.append(f"hydrobench wrote {frames} frames, the log has {_frames(ctx)}")

        def acquisition(r):
            for m in r.iter_metadata():
                if m.name == "acquisition":
                    return dict(m.metadata)
            return {}

        ma, mb = acquisition(ra), acquisition(rb)
        # the writer thread's queue (capacity, high-water mark) is hydrobench's machinery,
        # not an answer: the peer has none
        for m in (ma, mb):
            for k in [k for k in m if k.startswith("writer_queue_")]:
                del m[k]
        for k in sorted(set(ma) | set(mb)):
            if ma.get(k) != mb.get(k):
                problems.append(f"acquisition counter {k}: {ma.get(k)} vs {mb.get(k)}")
        attachments = [
            sorted((a.name, a.media_type, a.data) for a in r.iter_attachments()) for r in (ra, rb)
        ]
        if attachments[0] != attachments[1]:
            problems.append("attachments differ")
        if problems:
            return problems

        # the messages: every one, or those of every stride-th chunk (time windows of
        # hydrobench's chunks, read from both files through their chunk indexes)
        chunks = sorted(sa.chunk_indexes, key=lambda c: c.message_start_time)
        stride = 1 if frames <= FULL_COMPARE_FRAMES else max(1, len(chunks) // SAMPLED_CHUNKS)
        windows = [(c.message_start_time, c.message_end_time + 1) for c in chunks[::stride]]
        compared = 0
        for start, end in windows:
            xa, xb = _messages(ra, start, end), _messages(rb, start, end)
            if set(xa) != set(xb):
                problems.append(f"window {start}: topics {sorted(xa)} vs {sorted(xb)}")
            for topic in sorted(set(xa) & set(xb)):
                la, lb = xa[topic], xb[topic]
                if len(la) != len(lb):
                    problems.append(f"{topic}, window {start}: {len(la)} vs {len(lb)} messages")
                for (ta, da), (tb, db) in zip(la, lb):
                    if ta != tb:
                        problems.append(f"{topic}: log_time {ta} vs {tb}")
                    elif (p := _compare_message(topic, ta, da, db)) is not None:
                        problems.append(p)
                    compared += 1
                    if len(problems) >= 20:
                        return problems + ["(stopped after 20 differences)"]
        if compared == 0:
            problems.append("no messages compared")
    return problems


def notes(ctx: Context, medians: dict[str, float]) -> list[str]:
    frames = _frames(ctx)
    lines = []
    for name, seconds in medians.items():
        rate = frames / seconds
        lines.append(
            f"{name}: {rate:,.0f} frames/s = {rate / BUS_FRAMES_PER_S:,.1f} saturated 1 Mbit/s "
            f"classic CAN buses of 8-byte frames ({BUS_FRAMES_PER_S:,} frames/s each; "
            f"{rate / BUS_FRAMES_PER_S_STUFFED:,.1f} at {BUS_FRAMES_PER_S_STUFFED:,} frames/s "
            "with worst-case bit stuffing)"
        )
        if name == "hydrobench" and not ctx.quick:
            verdict = "met" if rate >= TARGET_FRAMES_PER_S else "NOT met"
            lines.append(f"hydrobench: target >= {TARGET_FRAMES_PER_S:,} frames/s: {verdict}")
    return lines

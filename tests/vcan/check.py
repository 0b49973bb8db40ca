#!/usr/bin/env python3
"""Host-side judge of the vcan harness (tests/vcan/run): reads what each scenario left in the
shared folder and checks it with `hydrobench-acquire info/export` and the official Python
`mcap` reader. Prints one PASS/FAIL line per check and per scenario; exits 1 on any FAIL.

Usage: check.py --out SHARE/out --in SHARE/in --repo REPO [--scenarios "all"|"a b ..."]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import traceback
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import canlog  # noqa: E402  (tests/vcan/canlog.py, next to this file)
import standdbc  # noqa: E402

ACQUIRE = os.environ.get("HYDROBENCH_ACQUIRE", "hydrobench-acquire")


@dataclass
class Scenario:
    """The checks of one scenario; `ok` is False as soon as one check failed."""

    name: str
    out: Path
    inp: Path
    repo: Path
    lines: list[str] = field(default_factory=list)
    ok: bool = True

    def check(self, cond: bool, what: str) -> bool:
        """Record one check: PASS/FAIL line with what was expected and found."""
        self.lines.append(f"  {'PASS' if cond else 'FAIL'} {self.name}: {what}")
        if not cond:
            self.ok = False
        return cond

    def fail(self, what: str) -> None:
        """Record a failed check."""
        self.check(False, what)

    def file(self, name: str) -> Path:
        """A file the guest half left, or a failed check when it is missing."""
        p = self.out / name
        if not p.exists():
            raise Missing(f"{name} missing from the scenario's output")
        return p


class Missing(Exception):
    """A file a scenario should have produced is not there."""


def acquire(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    """Run the recorder binary on the host (info/export/recover)."""
    return subprocess.run([ACQUIRE, *args], capture_output=True, text=True, check=check)


# ---- scenarios ---------------------------------------------------------------------------


def check_smoke(s: Scenario) -> None:
    """can-utils only: cangen -n 200 -I 123 -L 8 -D i -> candump -l sees all 200, in order."""
    frames = canlog.read(s.file("candump.log"))
    s.check(len(frames) == 200, f"candump saw {len(frames)} frames, expected 200")
    s.check(all(f.can_id == 0x123 for f in frames), "every frame has id 0x123")
    # -D i: the payload is a frame counter, little-endian over the 8 bytes (cangen.c).
    want = [i.to_bytes(8, "little") for i in range(len(frames))]
    s.check([f.data for f in frames] == want, "payloads count 0, 1, 2, ... (LE) in order")
    ts = [f.t_ns for f in frames]
    s.check(ts == sorted(ts), "timestamps are monotonic")


# ---- the recording, read two ways ----------------------------------------------------------

FLUSH_S = 0.5  # the recorder's default chunk flush interval (issue 2: at least every 500 ms)
MS = 1_000_000


def exported(s: Scenario, mcap: Path) -> list[canlog.Frame]:
    """The frames of a recording as `hydrobench-acquire export --candump` writes them."""
    out = mcap.with_suffix(".export.log")
    r = acquire("export", str(mcap), "--candump", str(out), "--force", check=False)
    if not s.check(r.returncode == 0, f"export {mcap.name} exit {r.returncode}"
                   + (f": {r.stderr[-300:].strip()}" if r.returncode else "")):
        return []
    return canlog.read(out)


def info(s: Scenario, mcap: Path) -> dict:
    """`hydrobench-acquire info --json` of a recording ({} and a FAIL when it fails)."""
    r = acquire("info", str(mcap), "--json", check=False)
    if not s.check(r.returncode == 0, f"info {mcap.name} exit {r.returncode}"
                   + (f": {r.stderr[-300:].strip()}" if r.returncode else "")):
        return {}
    return json.loads(r.stdout)


@dataclass
class PyRecording:
    """What the official Python `mcap` reader sees in a finished (indexed) file."""

    summary: object
    channels: dict  # id -> Channel
    schemas: dict  # id -> Schema
    messages: list  # (channel, log_time_ns, data)
    metadata: dict  # name -> dict
    attachments: list


_PY_CACHE: dict[Path, PyRecording | None] = {}


def py_read(s: Scenario, path: Path) -> PyRecording | None:
    """Read a finished file with the official reader (summary, messages, metadata); once."""
    if path not in _PY_CACHE:
        _PY_CACHE[path] = _py_read(s, path)
    return _PY_CACHE[path]


def _py_read(s: Scenario, path: Path) -> PyRecording | None:
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            summary = reader.get_summary()
            msgs = [(c, m.log_time, m.data)
                    for _, c, m in reader.iter_messages(log_time_order=True)]
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            attachments = [a.name for a in reader.iter_attachments()]
    except Exception as e:  # the official reader refusing the file is the finding
        s.fail(f"python mcap reader on {path.name}: {e!r}")
        return None
    if not s.check(summary is not None, f"{path.name} has a summary section (python reader)"):
        return None
    return PyRecording(summary, dict(summary.channels), dict(summary.schemas), msgs, metadata,
                       attachments)


def py_stream(path: Path) -> tuple[list, str]:
    """Every message a streaming read of a possibly unfinished file yields before it breaks,
    and how it ended (the official reader's StreamReader, no summary needed)."""
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    channels, msgs, end = {}, [], "end of file"
    with open(path, "rb") as f:
        try:
            for rec in StreamReader(f, emit_chunks=False).records:
                if isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    msgs.append((channels.get(rec.channel_id), rec.log_time, rec.data))
        except Exception as e:  # a cut file ends in an error; what came before is the point
            end = repr(e)
    return msgs, end


RAW_TOPIC = "/can/"  # acquire/store/src/sink/wire.rs: one raw channel per interface, /can/<iface>
RAW_SCHEMA = "hydrobench.CanFrame"


def raw_channels(rec: PyRecording, iface: str | None = None) -> list:
    """The raw-frame channels `/can/<iface>` (all, or the one of `iface`)."""
    return [ch for ch in rec.channels.values() if ch.topic.startswith(RAW_TOPIC)
            and (iface is None or ch.topic == RAW_TOPIC + iface)]


def raw_messages(rec: PyRecording, iface: str | None = None) -> list:
    """(log_time_ns, data) of the raw-frame messages, in log-time order."""
    ids = {c.id for c in raw_channels(rec, iface)}
    return sorted((t, d) for c, t, d in rec.messages if c.id in ids)


def decode_raw(t_ns: int, iface: str, b: bytes) -> canlog.Frame:
    """One raw message in the layout of the `hydrobench.CanFrame` schema (decoded here from
    the schema text, independently of the recorder's code): u32 id LE; u8 flags (bit0
    extended, 1 remote, 2 FD, 3 BRS, 4 ESI, 5 error, 6 FDF); u8 len; u8 raw_dlc; u8 0; data."""
    can_id = int.from_bytes(b[0:4], "little")
    flags, n = b[4], b[5]
    data = bytes(b[8:8 + n]) if not flags & 2 else b""
    if len(b) != 8 + len(data):
        raise ValueError(f"raw message of {len(b)} bytes at {t_ns} ns, header says len {n}")
    return canlog.Frame(t_ns, iface, can_id, data, extended=bool(flags & 1), rtr=bool(flags & 2),
                        fd=bool(flags & 4), fd_flags=(flags >> 3 & 1) | (flags >> 4 & 1) << 1,
                        error=bool(flags & 32))


def py_frames(rec: PyRecording, iface: str | None = None) -> list[canlog.Frame]:
    """The raw frames as the python reader decodes them, ordered by (log_time, sequence)."""
    out = []
    for c, t, d in rec.messages:
        if c.topic.startswith(RAW_TOPIC) and (iface is None or c.topic == RAW_TOPIC + iface):
            out.append(decode_raw(t, c.topic[len(RAW_TOPIC):], d))
    return sorted(out, key=lambda f: f.t_ns)


def same_frames(s: Scenario, what: str, got: list, want: list, tol_ns: int = MS) -> None:
    """Exactly the same frames (ids, payloads, kinds, interfaces, order), times within tol."""
    s.check(len(got) == len(want), f"{what}: {len(got)} frames, candump saw {len(want)}")
    diff = next((i for i, (g, w) in enumerate(zip(got, want)) if g.key() != w.key()), None)
    s.check(diff is None, f"{what}: same ids/payloads/order as candump"
            + ("" if diff is None else f" (first difference at #{diff}: {got[diff]} vs {want[diff]})"))
    worst = max((abs(g.t_ns - w.t_ns) for g, w in zip(got, want)), default=0)
    s.check(worst <= tol_ns, f"{what}: timestamps within {tol_ns / MS:g} ms of candump's "
            f"(worst {worst / 1000:.1f} us)")


def recorder_exit(s: Scenario, name: str = "acquire") -> None:
    """The recorder ended with status 0 on SIGTERM (its closing summary line is shown)."""
    rc = s.file(f"{name}.rc").read_text().strip()
    log = (s.out / f"{name}.log").read_text(errors="replace") if (s.out / f"{name}.log").exists() else ""
    last = log.strip().splitlines()[-1] if log.strip() else ""
    s.check(rc == "0", f"recorder {name} exited {rc} on SIGTERM: "
            + (last[:200] if rc == "0" else log[-400:]))


def counters(s: Scenario, mcap: Path) -> dict:
    """The final `acquisition` counters two ways: the metadata record as the python reader
    sees it (strings, acquire/store/src/sink/counters.rs Counters::to_metadata) and `info --json`'s
    "counters" object (the project's reader)."""
    rec = py_read(s, mcap)
    meta = rec.metadata.get("acquisition") if rec else None
    s.check(meta is not None, f"{mcap.name} has an 'acquisition' metadata record")
    return {"metadata": meta or {}, "info": info(s, mcap).get("counters", {})}


def counter(c: dict, src: str, key: str) -> int | None:
    """One counter (None when absent or not a number)."""
    v = c[src].get(key)
    try:
        return int(v)
    except (TypeError, ValueError):
        return None


# ---- scenarios that need the recorder --------------------------------------------------------


def check_replay(s: Scenario) -> None:
    """canplayer -> vcan0 -> recorder and candump: same frames, times within 1 ms, same
    decoded pressures (decoded here with tests/vcan/standdbc.py, not the recorder's code)."""
    src = (s.inp / "stand.log.source").read_text().strip() if (s.inp / "stand.log.source").exists() else "?"
    played = canlog.read(s.inp / "stand.log")
    seen = canlog.read(s.file("candump.log"))
    s.check(len(seen) == len(played), f"candump saw {len(seen)} of the {len(played)} frames "
            f"canplayer replayed (log from {src})")
    s.check([f.key()[1:] for f in seen] == [f.key()[1:] for f in played],
            "candump saw the log's frames (ids, payloads) in the log's order")
    recorder_exit(s)
    mcap = s.file("rec.mcap")
    c = counters(s, mcap)
    drops = counter(c, "metadata", "kernel_drops")
    s.check(drops == 0, f"no kernel drops on the recorder's socket (kernel_drops = {drops})")
    same_frames(s, "export", exported(s, mcap), seen)
    rec = py_read(s, mcap)
    if rec is None:
        return
    same_frames(s, "python reader /can/vcan0", py_frames(rec, "vcan0"), seen)
    # Decoded pressures: every pressure signal of every pressure frame candump saw, against the
    # JSON the recorder wrote on the decoded channel of that message at the same log_time.
    dbc = standdbc.parse(s.repo / "data" / "stand.dbc")
    by_time = {}
    for ch, t, data in rec.messages:
        if ch.message_encoding == "json":
            try:
                by_time.setdefault(t, []).append(json.loads(data))
            except ValueError:
                pass
    checked, bad = 0, []
    for f in seen:
        msg = dbc.get(f.can_id)
        if msg is None:
            continue
        for sig in msg.signals:
            if sig.unit != "MPa":
                continue
            want = sig.decode(f.data)
            cands = by_time.get(f.t_ns, [])
            if not cands:  # recorder log_time may be rounded differently: nearest within 1 ms
                near = [t for t in by_time if abs(t - f.t_ns) <= MS]
                cands = [m for t in near for m in by_time[t]]
            # /decoded/<Msg>: {"Sig": value|null, "invalid": {...}} (acquire/store/src/sink/json.rs)
            got = [v for m in cands if isinstance(v := m.get(sig.name), (int, float))]
            checked += 1
            if not any(abs(g - want) <= 0.0005 for g in got):  # MPa, the role column unit
                bad.append((f.t_ns, sig.name, want, got[:3]))
    s.check(checked > 0 and not bad, f"decoded pressures equal the log's: {checked - len(bad)} of "
            f"{checked} values within 0.0005 MPa" + (f"; first misses {bad[:3]}" if bad else ""))


def check_two_ifaces(s: Scenario) -> None:
    """vcan0 + vcan1 into one file: one raw channel per interface, every frame of each."""
    seen = canlog.read(s.file("candump.log"))
    recorder_exit(s)
    mcap = s.file("rec.mcap")
    got = exported(s, mcap)
    for iface, n in (("vcan0", 300), ("vcan1", 200)):
        want = [f for f in seen if f.iface == iface]
        s.check(len(want) == n, f"candump saw {len(want)} frames on {iface}, cangen sent {n}")
        same_frames(s, f"export {iface}", [f for f in got if f.iface == iface], want)
    rec = py_read(s, mcap)
    if rec is None:
        return
    for iface, n in (("vcan0", 300), ("vcan1", 200)):
        chans = raw_channels(rec, iface)
        s.check(len(chans) == 1, f"python reader: one raw channel for {iface}, found "
                f"{[c.topic for c in chans]}")
        same_frames(s, f"python reader /can/{iface}", py_frames(rec, iface),
                    [f for f in seen if f.iface == iface])


def check_canfd(s: Scenario) -> None:
    """CAN FD (and every kind mixed) on an MTU-72 vcan: recorded and exported back."""
    seen = canlog.read(s.file("candump.log"))
    s.check(len(seen) == 300, f"candump saw {len(seen)} frames, cangen sent 300")
    nfd = sum(f.fd for f in seen)
    s.check(nfd >= 150 and any(len(f.data) > 8 for f in seen),
            f"{nfd} FD frames among them, some longer than 8 bytes")
    recorder_exit(s)
    mcap = s.file("rec.mcap")
    got = exported(s, mcap)
    same_frames(s, "export", got, seen)
    rec = py_read(s, mcap)
    if rec is not None:
        same_frames(s, "python reader /can/vcan0", py_frames(rec, "vcan0"), seen)
    s.check(sum(f.fd for f in got) == nfd, "export keeps every FD frame's FD kind and flags")
    s.check([f.fd_flags for f in got if f.fd] == [f.fd_flags for f in seen if f.fd],
            "export keeps BRS/ESI flags of every FD frame")


def check_errors(s: Scenario) -> None:
    """Error frames counted (3, one bus-off); link down/up survived, gap logged, frames after."""
    seen = canlog.read(s.file("candump.log"))
    errs = [f for f in seen if f.error]
    s.check(len(errs) == 3, f"candump saw {len(errs)} error frames, 3 were injected")
    guest = s.file("guest.log").read_text()
    s.check("recorder alive after down/up" in guest, "recorder still running after vcan0 down/up")
    recorder_exit(s)
    mcap = s.file("rec.mcap")
    got = exported(s, mcap)
    same_frames(s, "export", got, seen)
    s.check(sum(f.can_id == 0x102 for f in got) == 100, "all 100 frames sent after the gap recorded")
    rec = py_read(s, mcap)
    if rec is not None:
        same_frames(s, "python reader /can/vcan0", py_frames(rec, "vcan0"), seen)
    c = counters(s, mcap)
    for src in ("metadata", "info"):
        nerr = counter(c, src, "error_frames")
        s.check(nerr == 3, f"{src}: error frames counted {nerr}, expected 3")
        nbo = counter(c, src, "bus_off")
        s.check(nbo == 1, f"{src}: bus-off events {nbo}, expected 1")
    # The gap: the recorder's notice on stderr (acquire/src/command/progress.rs prints "notice: ...").
    log = (s.out / "acquire.log").read_text(errors="replace")
    notice = [ln for ln in log.splitlines() if "vcan0" in ln and "down" in ln.lower()]
    s.check(bool(notice), f"the gap is logged by the recorder: {notice[:1] or log[-300:]}")
    if rec is not None:
        # ... and in the file: a /events notice between the last frame before the gap and the
        # first one after it.
        events = [(t, json.loads(d)) for c, t, d in rec.messages if c.topic == "/events"]
        gap = [t for t, e in events if e.get("kind") == "notice" and e.get("iface") == "vcan0"
               and "down" in str(e.get("message", "")).lower()]
        before = max((f.t_ns for f in seen if f.error), default=0)
        after = min((f.t_ns for f in seen if f.can_id == 0x102), default=0)
        s.check(len(gap) == 1 and before < gap[0] < after, f"the gap is in the file: {len(gap)} "
                f"/events notice(s) on vcan0 between the error frames and the frames after the gap")


# The live overload parts: the recorder may drop up to candump's drops x 1.02 + 5 over the
# five bursts (tests/vcan/README.md says why).
OVERLOAD_FACTOR = 1.02
OVERLOAD_SLACK = 5


def overload_allowance(candump_drops: int) -> int:
    """The most frames the recorder may drop beside candump -d's `candump_drops`."""
    return int(candump_drops * OVERLOAD_FACTOR) + OVERLOAD_SLACK


def check_overload(s: Scenario) -> None:
    """Kernel drops under bursts: SO_RXQ_OVFL count of the recorder vs candump -d, frozen
    (equal) and live, without and with a live viewer (the recorder drops no more)."""
    rcvbuf = s.file("rcvbuf").read_text().strip()
    bursts = int(s.file("bursts").read_text())
    for part in ("frozen", "live", "live_sub"):
        sent = 3000 * (1 if part == "frozen" else bursts)
        seen = canlog.read(s.file(f"candump-{part}.log"))
        cd_drops = canlog.total_drops(s.out / f"candump-{part}.log")
        cd_rx = sum(f.can_id == 0x123 for f in seen)
        s.check(any(f.can_id == 0x7FF for f in seen), f"{part}: candump got the marker frame")
        s.check(cd_rx + cd_drops == sent, f"{part}: candump received {cd_rx} + dropped {cd_drops}"
                f" = {cd_rx + cd_drops}, cangen sent {sent}")
        recorder_exit(s, f"acquire-{part}")
        mcap = s.file(f"rec-{part}.mcap")
        got = exported(s, mcap)
        rx = sum(f.can_id == 0x123 for f in got)
        c = counters(s, mcap)
        drops = {src: counter(c, src, "kernel_drops.vcan0") for src in ("metadata", "info")}
        s.check(drops["metadata"] == drops["info"], f"{part}: kernel drops in metadata "
                f"{drops['metadata']} = info's {drops['info']}")
        d = drops["metadata"] or 0
        s.check(rx + d == sent, f"{part}: recorder received {rx} + kernel drops {d} = {rx + d}, "
                f"cangen sent {sent}")
        if part == "frozen":
            s.check(cd_drops > 0, f"frozen: the kernel dropped frames ({cd_drops}, rcvbuf {rcvbuf})")
            s.check(d == cd_drops, f"frozen: recorder's SO_RXQ_OVFL drops {d} == candump -d's "
                    f"{cd_drops} (same rcvbuf, both stopped during the burst)")
            continue
        # Both readers drain while cangen sends, on the one emulated CPU: the recorder must
        # drain its socket at least as fast as candump does (issue 19: 419 vs 75 of 3000),
        # judged within candump's own spread from run to run (README: "The live halves").
        allowed = overload_allowance(cd_drops)
        s.check(d <= allowed, f"{part}: the recorder dropped {d} of {sent}, no more than "
                f"candump -d beside it ({cd_drops}) x {OVERLOAD_FACTOR} + {OVERLOAD_SLACK} = "
                f"{allowed} (rcvbuf {rcvbuf}, {bursts} bursts)"
                + (" (neither dropped: the VM kept up, no overload this run)" if d == cd_drops == 0 else ""))
        if part == "live_sub":
            live_viewer(s, part, s.file(f"sub-{part}.ws"), mcap)


def ws_session(path: Path) -> tuple[str, list, list, str]:
    """What a Foxglove WebSocket server sent, captured on the viewer's side (busybox nc in
    the guest, tests/vcan/guest/lib.sh sub_start): the HTTP response head, the JSON text
    messages, the binary Message Data frames as (subscription id, log time ns, bytes) and
    how the capture ends ("" at its end, "close", or what is wrong). Server frames are
    unmasked (RFC 6455 5.1); Message Data is opcode 0x01, u32 subscription id, u64 log
    time, the message (little-endian; ws-protocol spec)."""
    b = path.read_bytes()
    head, sep, rest = b.partition(b"\r\n\r\n")
    if not sep:
        return head.decode(errors="replace"), [], [], "no HTTP response"
    texts: list = []
    data: list = []
    pos, frag, end = 0, None, ""
    while pos + 2 <= len(rest):
        b0, b1 = rest[pos], rest[pos + 1]
        n, p = b1 & 0x7F, pos + 2
        if n == 126:
            n, p = int.from_bytes(rest[p:p + 2], "big"), p + 2
        elif n == 127:
            n, p = int.from_bytes(rest[p:p + 8], "big"), p + 8
        if b1 & 0x80:
            return head.decode(errors="replace"), texts, data, f"masked server frame at byte {pos}"
        if p + n > len(rest):
            end = f"cut inside the frame at byte {pos}"
            break
        payload, pos = rest[p:p + n], p + n
        if b0 & 0x0F == 0 and frag is not None:  # continuation
            frag = (frag[0], frag[1] + payload)
        else:
            frag = (b0 & 0x0F, payload)
        if not b0 & 0x80:
            continue
        op, payload = frag
        frag = None
        if op == 1:
            texts.append(json.loads(payload))
        elif op == 2 and payload[:1] == b"\x01" and len(payload) >= 13:
            sub = int.from_bytes(payload[1:5], "little")
            t = int.from_bytes(payload[5:13], "little")
            data.append((sub, t, payload[13:]))
        elif op == 8:
            end = "close"
            break
    return head.decode(errors="replace"), texts, data, end


def live_viewer(s: Scenario, what: str, ws: Path, mcap: Path) -> None:
    """The viewer subscribed to channels 1..16 (subscription id = channel id) before any frame
    was sent: it was advertised the file's channels and got every message of each, byte for
    byte with the file's log time, and no message was dropped for it."""
    head, texts, data, end = ws_session(ws)
    status = head.splitlines()[0] if head else ""
    s.check(" 101 " in status and "sec-websocket-protocol: foxglove.websocket.v1" in head.lower(),
            f"{what}: WebSocket handshake with the Foxglove subprotocol ({status!r})")
    s.check(end in ("", "close"), f"{what}: the viewer's capture ends cleanly ({end or 'at its end'})")
    ops = [t.get("op") for t in texts]
    s.check(ops[:2] == ["serverInfo", "advertise"], f"{what}: serverInfo then advertise ({ops[:2]})")
    adv = {c["id"]: c["topic"] for t in texts if t.get("op") == "advertise" for c in t["channels"]}
    rec = py_read(s, mcap)
    if rec is None:
        return
    chans = {i: c.topic for i, c in rec.channels.items()}
    s.check(adv == chans, f"{what}: advertised channels = the file's ({len(adv)} vs {len(chans)})")
    slow = [t["message"] for t in texts if t.get("op") == "status" and "too slow" in t.get("message", "")]
    s.check(not slow, f"{what}: no message dropped for the viewer" + (f" ({slow[-1]})" if slow else ""))
    want: dict = {}
    for ch, t, d in rec.messages:
        want.setdefault(ch.id, []).append((t, bytes(d)))
    got: dict = {}
    for sub, t, d in data:
        got.setdefault(sub, []).append((t, d))
    for cid in sorted(want):
        w = sorted(want[cid])
        g = sorted(got.get(cid, []))
        s.check(g == w, f"{what}: {chans[cid]}: the viewer got {len(g)} messages, the file has "
                f"{len(w)}" + ("" if g == w else " (not the same bytes and log times)"))


def check_live(s: Scenario) -> None:
    """Live streaming while recording the stand's full-rate traffic: no kernel drop, the file
    holds every frame sent, the viewer every message of the file."""
    played = canlog.read(s.inp / "stand.log")
    seen = canlog.read(s.file("candump.log"))
    s.check(len(seen) == len(played), f"candump saw {len(seen)} of the {len(played)} frames "
            "canplayer sent")
    recorder_exit(s)
    mcap = s.file("rec.mcap")
    c = counters(s, mcap)
    drops = counter(c, "metadata", "kernel_drops")
    s.check(drops == 0, f"no kernel drops on the recorder's socket while streaming (kernel_drops = {drops})")
    frames = counter(c, "metadata", "frames")
    s.check(frames == len(played), f"the file counts {frames} frames, canplayer sent {len(played)}")
    same_frames(s, "export", exported(s, mcap), seen)
    live_viewer(s, "live", s.file("sub.ws"), mcap)


def check_stopping(s: Scenario) -> None:
    """SIGTERM: complete indexed file. SIGKILL: every frame older than the flush interval is
    in the file left behind, and `recover` makes a valid file of it."""
    seen = canlog.read(s.file("candump.log"))
    recorder_exit(s, "acquire-term")
    term = s.file("term.mcap")
    same_frames(s, "SIGTERM export", exported(s, term), seen)
    rec = py_read(s, term)
    if rec is not None:
        s.check(len(rec.summary.chunk_indexes) > 0, f"SIGTERM file indexed: "
                f"{len(rec.summary.chunk_indexes)} chunk indexes")
        st = rec.summary.statistics
        s.check(st is not None and st.message_count == len(rec.messages),
                f"SIGTERM file statistics: {st.message_count if st else None} messages, "
                f"{len(rec.messages)} read")
        s.check(len(raw_messages(rec, "vcan0")) == 1000, "SIGTERM file: 1000 raw messages")
    data = term.read_bytes()
    s.check(data[-8:] == b"\x89MCAP0\r\n", "SIGTERM file ends with the MCAP magic")

    # SIGKILL: the marker 0x7FE dates the kill (sent right before kill -9).
    seen = canlog.read(s.file("candump-kill.log"))
    marker = next((f for f in seen if f.can_id == 0x7FE), None)
    if not s.check(marker is not None, "candump saw the kill marker 0x7FE"):
        return
    kill = s.file("kill.mcap")
    msgs, end = py_stream(kill)
    got = {t for ch, t, _ in msgs if ch is not None and ch.topic == RAW_TOPIC + "vcan0"}
    # Older than the flush interval, plus 250 ms for the emulated CPU's scheduling.
    horizon = marker.t_ns - int((FLUSH_S + 0.25) * 1e9)
    old = [f for f in seen if f.t_ns < horizon]
    missing = [f for f in old if not any(abs(f.t_ns - t) <= MS for t in got)] if len(got) < 50_000 else []
    s.check(len(old) > 0 and not missing, f"SIGKILL file: {len(old) - len(missing)} of the {len(old)} "
            f"frames older than {FLUSH_S + 0.25:g} s before the kill read back by the python stream "
            f"reader ({len(msgs)} messages; stream ended: {end[:120]})")
    fixed = s.out / "fixed.mcap"
    r = acquire("recover", str(kill), "--out", str(fixed), "--force", check=False)
    if not s.check(r.returncode == 0, f"recover exit {r.returncode}: {r.stderr[-300:].strip()}"):
        return
    rec = py_read(s, fixed)
    if rec is not None:
        n = len(raw_messages(rec, "vcan0"))
        s.check(n >= len(old), f"recovered file: {n} raw messages >= the {len(old)} old frames")
    got = exported(s, fixed)
    same_frames(s, "recovered export (prefix of candump's)", got, seen[: len(got)])
    s.check(info(s, fixed) != {}, "info reads the recovered file")


def check_canopen(s: Scenario) -> None:
    """The recorder as the CANopen master of the virtual CANopen stand (sim --protocol canopen
    --iface vcan0): PDOs decoded in MPa without a DBC (each value equal to its candump frame
    decoded here by hand, CiA 301 little-endian: node 5 INTEGER32 in 0.1 kPa, node 6 REAL32
    in MPa), node 6's loss and restart in /events, both identities in the run metadata, and
    candump's view of what the recorder sent (SDO requests, NMT Start, the second Start
    after node 6's boot-up)."""
    import struct

    sim_rc = s.file("sim.rc").read_text().strip()
    s.check(sim_rc == "0", f"sim --protocol canopen exited {sim_rc}: "
            + (s.out / "sim.log").read_text(errors="replace")[-300:].strip())
    recorder_exit(s)
    seen = canlog.read(s.file("candump.log"))
    std = [f for f in seen if not f.extended and not f.error]
    boot6 = [f.t_ns for f in std if f.can_id == 0x706 and f.data == b"\x00"]
    s.check(len(boot6) == 2, f"candump: node 6 booted twice (power-up, after its outage): "
            f"{len(boot6)} boot-ups 706#00")
    nmt = [f for f in std if f.can_id == 0x000]
    start5 = [f.t_ns for f in nmt if f.data in (b"\x01\x05", b"\x01\x00")]
    start6 = [f.t_ns for f in nmt if f.data in (b"\x01\x06", b"\x01\x00")]
    s.check(bool(start5) and bool(start6), f"candump: NMT Start to node 5 ({len(start5)}) and 6 "
            f"({len(start6)}): {' '.join(f.data.hex() for f in nmt)}")
    for node in (5, 6):
        req = [f for f in std if f.can_id == 0x600 + node]
        resp = [f for f in std if f.can_id == 0x580 + node]
        s.check(len(req) > 0 and len(resp) > 0, f"candump: SDO requests 0x{0x600 + node:X} "
                f"({len(req)}) answered on 0x{0x580 + node:X} ({len(resp)})")
        ups = [f for f in req if f.data[:1] == b"\x40"]
        s.check(len(ups) >= 4, f"candump: node {node}: {len(ups)} SDO upload requests (40 ..)")
        writes = [f for f in req if f.data[:1] and f.data[0] >> 5 == 1]
        s.check(not writes, f"candump: no SDO download to node {node} ({len(writes)})")
    if len(boot6) == 2:
        again = [t for t in start6 if t > boot6[1]]
        s.check(bool(again) and again[0] - boot6[1] < 2000 * MS,
                f"candump: a second NMT Start for node 6 after its boot-up "
                f"({(again[0] - boot6[1]) / MS:.1f} ms later)" if again else
                "candump: a second NMT Start for node 6 after its boot-up (none)")
        first = [t for t in start6 if t < boot6[1]]
        s.check(bool(first), "candump: node 6 started once before its outage")
        # the outage in the bus's own order (the VM's wall clock stretches and, catching up,
        # squeezes it): from node 6's last frame before its second boot-up to that boot-up,
        # node 5 sends 1 s of TPDOs (3.5 .. 4.499 s: 1000) and node 6 nothing
        k = max(i for i, f in enumerate(std) if f.can_id == 0x706 and f.t_ns == boot6[1])
        j = max((i for i in range(k) if std[i].can_id in (0x186, 0x706, 0x586, 0x086)),
                default=0)
        n5 = sum(1 for f in std[j + 1:k] if f.can_id == 0x185)
        s.check(std[j].can_id == 0x186 and n5 == 1000,
                f"candump: node 6 silent for 1 s of bus time: {n5} TPDOs of node 5 between its "
                f"last frame (0x{std[j].can_id:X}) and its boot-up, expected 1000")
    # TPDOs at 1 kHz in the bus's own time: exactly 100 of a node between two of its
    # heartbeats (every 100 ms) while it is operational. (The wall-clock rate is the
    # emulated CPU's: shown, not judged.)
    for node in (5, 6):
        counts, n, after_hb = [], 0, False
        for f in std:
            if f.can_id == 0x700 + node:
                if after_hb and f.data == b"\x05":
                    counts.append(n)
                after_hb, n = f.data == b"\x05", 0
            elif f.can_id == 0x180 + node:
                n += 1
        full = [c for c in counts if c]
        s.check(len(full) >= 10 and all(c == 100 for c in full),
                f"candump: node {node}: 100 TPDOs between consecutive operational heartbeats "
                f"({len(full)} intervals, counts {sorted(set(full))})")
        tpdo = [f.t_ns for f in std if f.can_id == 0x180 + node]
        if len(tpdo) > 1:
            rate = (len(tpdo) - 1) / ((tpdo[-1] - tpdo[0]) / 1e9)
            s.lines.append(f"  INFO {s.name}: node {node}'s TPDOs at {rate:.0f} Hz of wall time "
                           "in the VM (the emulated CPU's pace)")
    emcy = [f.data for f in std if f.can_id == 0x085]
    s.check(emcy[:2] == [bytes.fromhex("0050010200000000"), bytes.fromhex("0000000200000000")],
            f"candump: node 5's EMCY 0x5000 (channel 2) and its reset: {[e.hex() for e in emcy]}")

    mcap = s.file("rec.mcap")
    rec = py_read(s, mcap)
    if rec is None:
        return
    run = rec.metadata.get("run", {})
    for node, serial in ((5, "2026005"), (6, "2026006")):
        k = f"canopen.node{node}."
        got = {x: run.get(k + x) for x in ("serial_number", "vendor_id", "product_code",
                                           "revision_number", "device_name")}
        s.check(got["serial_number"] == serial and all(got.values()),
                f"run metadata: node {node}'s identity {got}")
    acq = rec.metadata.get("acquisition", {})
    s.check(acq.get("canopen.node6.restarts") == "1",
            f"acquisition: node 6 restarted {acq.get('canopen.node6.restarts')} time(s)")
    timed = [(t, json.loads(d).get("message", "")) for c, t, d in rec.messages
             if c.topic == "/events"]
    events = [m for _, m in timed]
    # lost while the stand still ran (when it ends, every node is lost: not counted)
    last_hb = max((f.t_ns for f in std if f.can_id in (0x705, 0x706)), default=0)
    for node, want in ((5, 0), (6, 1)):
        lost = [(t, m) for t, m in timed if m.startswith(f"CANopen node {node} lost") and t < last_hb]
        s.check(len(lost) == want, f"/events: node {node} lost {len(lost)} time(s) while the "
                f"stand ran, expected {want}: {[m for _, m in lost][:3]}")
    for what in ("CANopen node 6 lost", "CANopen node 6 is back (boot-up)",
                 "CANopen node 6 booted (boot-up message): NMT Start sent",
                 "CANopen node 5 EMCY 0x5000"):
        s.check(any(e.startswith(what) for e in events), f"/events: {what!r}")
    # every TPDO decoded as candump's frame decodes by hand (the file's DBC came from the
    # survey; the frames are matched by time within 1 ms, in order)
    hand = {0x185: lambda d: [v / 1e4 for v in struct.unpack("<ii", d)],
            0x186: lambda d: list(struct.unpack("<ff", d))}
    names = {0x185: ("N5_9130_01", "N5_9130_02"), 0x186: ("N6_6130_01", "N6_6130_02")}
    topics = {0x185: "/decoded/N5_TPDO1", 0x186: "/decoded/N6_TPDO1"}
    for cob, topic in topics.items():
        decoded = [(t, json.loads(d)) for c, t, d in rec.messages if c.topic == topic]
        frames = [f for f in std if f.can_id == cob]
        s.check(len(decoded) == len(frames), f"{topic}: {len(decoded)} messages, candump saw "
                f"{len(frames)} frames 0x{cob:X}")
        bad, worst = 0, 0.0
        for (t, d), f in zip(decoded, frames):
            want = hand[cob](f.data)
            for name, w in zip(names[cob], want):
                v = d.get(name)
                ok = v is not None and abs(t - f.t_ns) <= MS and (
                    abs(v - w) <= 1e-9 * max(1.0, abs(w)) or (abs(w) > 1e5 and v > 1e5))
                bad += not ok
                if v is not None and abs(w) < 1e5:
                    worst = max(worst, abs(v - w))
        s.check(bad == 0 and decoded, f"{topic}: every value in MPa equals candump's payload "
                f"decoded by hand ({bad} differ, worst {worst:.2e} MPa)")


def trigger_spans(seen: list, pre_ns: int, post_ns: int) -> list[tuple[int, int]]:
    """The spans `--trigger 'p_piston > 15MPa'` asks for, from candump's frames: each 0x101
    frame whose P_Piston (bytes 0-1, little-endian, 0.001 MPa: data/stand.dbc) is above
    15 MPa asks for [t - pre, t + post]; spans that overlap or touch are one."""
    spans: list[list[int]] = []
    for f in seen:
        if f.can_id != 0x101 or int.from_bytes(f.data[0:2], "little") * 0.001 <= 15.0:
            continue
        a, b = f.t_ns - pre_ns, f.t_ns + post_ns
        if spans and a <= spans[-1][1] + 1:
            spans[-1][1] = max(spans[-1][1], b)
        else:
            spans.append([a, b])
    return [(a, b) for a, b in spans]


def check_trigger(s: Scenario) -> None:
    """(a) `record --trigger 'p_piston > 15MPa' --pre 100ms --post 150ms` of a 300-frame
    burst: one file per span (trig-001.mcap, ...), each holding exactly candump's frames of
    its span (first and last frame to the frame), the frames outside counted as discarded.
    (b) SIGHUP between two bursts of 100 frames: hup.mcap holds the first, hup-001.mcap the
    second, both complete."""
    seen = canlog.read(s.file("candump.log"))
    s.check(len(seen) == 600, f"candump saw {len(seen)} of the 600 frames canplayer sent")
    recorder_exit(s)
    spans = trigger_spans(seen, 100 * MS, 150 * MS)
    s.check(len(spans) == 2, f"candump's frames ask for {len(spans)} spans (two pulses)")
    inside = 0
    for n, (a, b) in enumerate(spans, 1):
        want = [f for f in seen if a <= f.t_ns <= b]
        inside += len(want)
        got = exported(s, s.file(f"trig-{n:03}.mcap"))
        same_frames(s, f"span {n}", got, want)
        if got and want:
            s.check(got[0].key() == want[0].key() and got[-1].key() == want[-1].key(),
                    f"span {n}: first and last frame are candump's {want[0].can_id:#x}#"
                    f"{want[0].data.hex()} .. {want[-1].can_id:#x}#{want[-1].data.hex()}")
    s.check(not (s.out / f"trig-{len(spans) + 1:03}.mcap").exists(), "no file beyond the spans")
    rec = py_read(s, s.out / f"trig-{len(spans):03}.mcap")
    if rec is not None:
        run = rec.metadata.get("run", {})
        s.check(run.get("trigger.outside") == "discarded", f"run metadata trigger.outside = "
                f"{run.get('trigger.outside')!r}")
    # (b)
    seen = canlog.read(s.file("candump-hup.log"))
    s.check(len(seen) == 200, f"candump saw {len(seen)} of the 200 frames")
    recorder_exit(s, "acquire-hup")
    log = s.file("acquire-hup.log").read_text(errors="replace")
    s.check("SIGHUP: started the next file" in log, "the recorder says SIGHUP started the next file")
    same_frames(s, "before SIGHUP (hup.mcap)", exported(s, s.file("hup.mcap")), seen[:100])
    same_frames(s, "after SIGHUP (hup-001.mcap)", exported(s, s.file("hup-001.mcap")), seen[100:])
    for name in ("hup.mcap", "hup-001.mcap"):
        rec = py_read(s, s.out / name)
        if rec is not None:
            s.check(len(rec.summary.chunk_indexes) > 0 and "acquisition" in rec.metadata,
                    f"{name} is complete: indexed, with its acquisition record")


CHECKS = {
    "smoke": check_smoke,
    "replay": check_replay,
    "two_ifaces": check_two_ifaces,
    "canfd": check_canfd,
    "errors": check_errors,
    "overload": check_overload,
    "stopping": check_stopping,
    "live": check_live,
    "canopen": check_canopen,
    "trigger": check_trigger,
}
NEEDS_RECORDER = set(CHECKS) - {"smoke"}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--in", dest="inp", type=Path, required=True)
    ap.add_argument("--repo", type=Path, required=True)
    ap.add_argument("--scenarios", default="all")
    a = ap.parse_args()
    wanted = a.scenarios.split()
    have_acquire = (a.inp / "have_acquire").read_text().strip() == "1"
    failed = []
    for name, fn in CHECKS.items():
        if "all" not in wanted and name not in wanted:
            continue
        s = Scenario(name, a.out / name, a.inp, a.repo)
        if name in NEEDS_RECORDER and not have_acquire:
            s.fail(f"not run: the recorder binary {ACQUIRE} was not found")
        elif not s.out.is_dir():
            s.fail("not run: no output folder (the VM stopped before it)")
        else:
            rc = (s.out / "guest.rc").read_text().strip()
            span = (s.out / "guest.uptime").read_text().split()
            s.check(rc == "0", f"guest half exited {rc}" + (" (its time limit)" if rc == "124" else "")
                    + f" after {float(span[1]) - float(span[0]):.1f} s of VM time")
            try:
                fn(s)
            except Missing as e:
                s.fail(str(e))
            except Exception as e:  # a crash of the checker is a failed check, with its trace
                s.fail(f"checker raised {e!r}\n{traceback.format_exc()}")
        print(f"{'PASS' if s.ok else 'FAIL'} {name}")
        print("\n".join(s.lines))
        if not s.ok:
            failed.append(name)
    if failed:
        print(f"vcan: {len(failed)} scenario(s) failed: {' '.join(failed)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

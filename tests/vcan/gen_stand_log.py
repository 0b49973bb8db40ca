#!/usr/bin/env python3
"""Deterministic candump log in the stand's DBC traffic, for the replay scenario of the vcan
harness, until the virtual stand (`hydrobench-acquire sim --candump`) exists; tests/vcan/run
prefers the simulator when it has that subcommand.

Every message of the DBC is sent at its GenMsgCycleTime (pressures, whose names start with
p_/P or whose unit is MPa/bar, at 1 ms when no cycle time is given; others at 10 ms). Each
signal follows a smooth waveform inside 5..95 % of its range: the sensor's `valid` range from
stand.toml for the signals it maps to a role, else the DBC's [min|max] (raw range when the DBC
gives [0|0]), so no J1939 error/not-available code and no out-of-range value is produced.
Multiplexed messages cycle through their multiplexor values.

Usage: gen_stand_log.py DBC [--stand stand.toml] [--seconds 2.0] [--iface vcan0] > stand.log
"""

from __future__ import annotations

import argparse
import math
import sys
import tomllib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import standdbc  # noqa: E402

T0_NS = 1_767_225_600_000_000_000  # 2026-01-01T00:00:00Z, a fixed epoch: same log every run


def is_pressure(msg: standdbc.Message) -> bool:
    """A pressure transducer message (1 kHz on the stand)."""
    return any(s.unit.lower() in ("mpa", "bar", "kpa", "pa") for s in msg.signals)


def valid_ranges(stand: Path | None) -> dict[tuple[str, str], tuple[float, float]]:
    """(message, signal) -> valid range in the DBC signal's unit, from stand.toml's roles."""
    if stand is None:
        return {}
    out = {}
    for role in tomllib.loads(stand.read_text()).get("roles", {}).values():
        lo, hi = role["valid"]
        if role.get("unit") == "deg":  # stand.toml gives angles in rad (the trace unit)
            lo, hi = math.degrees(lo), math.degrees(hi)
        out[(role["message"], role["signal"])] = (lo, hi)
    return out


def value(sig: standdbc.Signal, k: int, t_s: float, valid: tuple[float, float] | None) -> int:
    """Raw value of signal number k at time t: a sine inside 5..95 % of its range."""
    lo, hi = valid or (sig.minimum, sig.maximum)
    rlo, rhi = sig.raw_limits()
    if lo == hi == 0:
        lo, hi = rlo * sig.factor + sig.offset, rhi * sig.factor + sig.offset
    mid, amp = (lo + hi) / 2, (hi - lo) * 0.45
    phys = mid + amp * math.sin(2 * math.pi * (0.7 + 0.3 * k) * t_s + k)
    raw = round((phys - sig.offset) / sig.factor)
    # Stay inside the physical range after rounding, and off the J1939 reserved top codes.
    top = rlo + int((rhi - rlo) * 0.95)
    return max(rlo, min(raw, top))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("dbc", type=Path)
    ap.add_argument("--stand", type=Path)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--iface", default="vcan0")
    a = ap.parse_args()
    messages = standdbc.parse(a.dbc)
    valid = valid_ranges(a.stand)
    if not messages:
        print(f"{a.dbc}: no BO_ messages", file=sys.stderr)
        return 1
    events = []
    for n, msg in enumerate(sorted(messages.values(), key=lambda m: m.frame_id)):
        period_ms = msg.cycle_ms or (1 if is_pressure(msg) else 10)
        mux = msg.multiplexor()
        mux_values = sorted({int(s.mux[1:]) for s in msg.signals if s.mux and s.mux != "M"})
        count = int(a.seconds * 1000 / period_ms)
        for i in range(count):
            # Spread messages over the period (n * 37 us) so frames have distinct times.
            t_ns = T0_NS + i * period_ms * 1_000_000 + n * 37_000
            buf = bytearray(msg.length)
            mv = mux_values[i % len(mux_values)] if mux and mux_values else None
            if mux is not None and mv is not None:
                mux.encode_raw(buf, mv)
            for k, sig in enumerate(msg.signals):
                if sig.mux == "M" or (sig.mux and int(sig.mux[1:]) != mv):
                    continue
                if sig.name.lower() == "counter":  # a rolling counter, as the stand sends it
                    raw = i % (1 << sig.length)
                else:
                    raw = value(sig, k, (t_ns - T0_NS) / 1e9, valid.get((msg.name, sig.name)))
                sig.encode_raw(buf, raw)
            ident = f"{msg.frame_id:08X}" if msg.extended else f"{msg.frame_id:03X}"
            events.append((t_ns, f"{ident}#{buf.hex().upper()}"))
    events.sort()
    out = sys.stdout
    for t_ns, frame in events:
        out.write(f"({t_ns // 1_000_000_000}.{t_ns // 1000 % 1_000_000:06d}) {a.iface} {frame}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

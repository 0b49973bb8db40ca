"""Peer of `hydrobench-acquire import`: candump -l log -> decoded MCAP, in Python.

    import_can.py IN.log DBC STAND.toml OUT.mcap

The tools a user would otherwise pick: python-can's candump log reader
(can.CanutilsLogReader), cantools decoding with the stand's DBC, and the Python `mcap`
writer. It does the work acquire/store/src/sink/ does and writes what it writes:

- one raw channel per interface (`/can/<iface>`, schema hydrobench.CanFrame, the 8-byte
  header + payload layout of sink::encode_raw);
- one `/decoded/<Message>` JSON channel per DBC message with the sink's JSON schema and
  channel metadata (can_id, unit.*, role.*, mux.*), one JSON object per frame:
  {"Sig": value|null, ..., "invalid": {"Sig": "error"|"not_available"|"out_of_range"}};
- role signals (data/stand.toml) converted to their trace column unit (deg -> rad) and
  checked against the stand's valid range, other signals against the DBC [min|max];
  J1939 markers on unsigned 2/8/16/24/32-bit signals (top byte 0xFE error, 0xFF not
  available; 2-bit: 2, 3);
- an empty `/events` channel, the `run` metadata, the stand.dbc / stand.toml attachments,
  the `acquisition` counters (frames per id, values per status, ...);
- zstd chunks closed every 500 ms of frame time (the sink's flush period).

python-can hands out timestamps as float seconds; candump -l writes microseconds, so
log_time = round(t * 1e6) * 1000 ns recovers the exact time of the line.
"""

from __future__ import annotations

import json
import math
import sys
import time
import tomllib

import can
import cantools
from mcap.writer import CompressionType, Writer

FLUSH_NS = 500_000_000

RAW_LAYOUT = (
    "hydrobench.CanFrame v1, little-endian: u32 id (11 or 29 bits, no flag bits); "
    "u8 flags (bit0 extended id, bit1 remote request, bit2 CAN FD, bit3 BRS, bit4 ESI, "
    "bit5 error frame (id = CAN_ERR class bits), bit6 FDF); "
    "u8 len (payload bytes; requested length for remote frames); u8 raw_dlc (classic "
    "8-byte frames: DLC 9..15, else 0); u8 reserved = 0; "
    "then len payload bytes (none for remote frames). log_time = receive time "
    "[ns since the Unix epoch]."
)

EVENTS_SCHEMA = (
    '{"type":"object","title":"hydrobench event","properties":{"kind":{"type":"string",'
    '"enum":["drop","notice","mark"]},"message":{"type":"string"},"text":{"type":"string"},'
    '"source":{"type":"string"},"iface":{"type":"string"},'
    '"iface_index":{"type":"integer"},"dropped":{"type":"integer"},"total":{"type":"integer"}},'
    '"required":["kind"]}'
)

# role key -> (trace column, column unit), as acquire/can/src/stand.rs
ROLES = {
    "phi": ("phi_rad", "rad"),
    "p_piston": ("p_piston_mpa", "MPa"),
    "p_rod": ("p_rod_mpa", "MPa"),
    "p_accumulator": ("p_accumulator_mpa", "MPa"),
    "p_pump": ("p_pump_mpa", "MPa"),
    "valve": ("valve_pct", "%"),
    "t_oil": ("t_oil_c", "degC"),
}
TO_COLUMN = {
    ("MPa", "MPa"): 1.0,
    ("MPa", "bar"): 0.1,
    ("MPa", "kPa"): 1e-3,
    ("MPa", "Pa"): 1e-6,
    ("rad", "rad"): 1.0,
    ("rad", "deg"): math.pi / 180.0,
    ("%", "%"): 1.0,
    ("degC", "degC"): 1.0,
}
VALID, ERROR, NOT_AVAILABLE, OUT_OF_RANGE, UNKNOWN_MUX = 0, 1, 2, 3, 4
STATUS = ["valid", "error", "not_available", "out_of_range", "unknown_mux"]


def pgn(frame_id: int) -> int:
    """J1939-21 parameter group number of a 29-bit id (PDU1: destination masked)."""
    p = frame_id >> 8 & 0x3FFFF
    return p & ~0xFF if (p >> 8 & 0xFF) < 240 else p


def id_text(key: int) -> str:
    if key & (1 << 30):
        return f"ERR{key & 0x1FFFFFFF:08X}"
    if key & (1 << 31):
        return f"{key & 0x1FFFFFFF:08X}"
    return f"{key:03X}"


class SignalPlan:
    """What the sink's decoder knows of one signal (acquire/can/src/decode/)."""

    def __init__(self, sig, role, j1939):
        self.name = sig.name
        self.sig = sig
        self.role = role
        self.mux_ids = sig.multiplexer_ids  # None unless multiplexed
        self.is_mux = sig.is_multiplexer
        unit = sig.unit or ""
        if role is not None:
            column_unit = ROLES[role["key"]][1]
            self.to_column = TO_COLUMN[(column_unit, role["unit"])]
            self.unit = column_unit
            self.valid = tuple(role["valid"])
        else:
            self.to_column = 1.0
            self.unit = unit
            lo, hi = sig.minimum, sig.maximum
            self.valid = (lo, hi) if lo is not None and hi is not None and lo < hi else None
        # J1939 markers only on J1939 messages (stand.toml [j1939] messages, or the DBC's
        # J1939 attributes, which stand.dbc does not use)
        self.markers = j1939 and not sig.is_signed and sig.length in (2, 8, 16, 24, 32)
        self.shift = sig.length - 8
        lo_hi = self.valid
        if lo_hi is not None:
            lo, hi = lo_hi
            self.lo = lo - 1e-9 * max(abs(lo), 1.0)
            self.hi = hi + 1e-9 * max(abs(hi), 1.0)

    def status(self, raw: int, value: float) -> int:
        if not math.isfinite(value):
            return ERROR
        if self.markers:
            if self.sig.length == 2:
                if raw == 2:
                    return ERROR
                if raw == 3:
                    return NOT_AVAILABLE
            else:
                top = raw >> self.shift
                if top == 0xFE:
                    return ERROR
                if top == 0xFF:
                    return NOT_AVAILABLE
        if self.valid is not None and (value < self.lo or value > self.hi):
            return OUT_OF_RANGE
        return VALID


def main() -> int:
    log_path, dbc_path, stand_path, out_path = sys.argv[1:5]
    with open(dbc_path, encoding="utf-8") as f:
        dbc_text = f.read()
    with open(stand_path, encoding="utf-8") as f:
        stand_text = f.read()
    stand = tomllib.loads(stand_text)
    db = cantools.database.load_string(dbc_text, database_format="dbc", strict=False)
    j1939_messages = set(stand.get("j1939", {}).get("messages", []))
    roles = {}
    for key, r in stand.get("roles", {}).items():
        roles[(r["message"], r["signal"])] = dict(r, key=key)

    out = open(out_path, "wb")
    w = Writer(out, compression=CompressionType.ZSTD, chunk_size=4 << 20)
    w.start(profile="", library="python-can+cantools+mcap peer")
    started = time.time_ns()
    w.add_metadata(
        "run",
        {
            "stand": stand["stand"]["name"],
            "source": f"candump:{log_path}",
            "tool": "bench/peers/import_can.py",
            "started_unix_ns": str(started),
        },
    )
    w.add_attachment(0, 0, "stand.dbc", "text/x-dbc", dbc_text.encode())
    w.add_attachment(0, 0, "stand.toml", "application/toml", stand_text.encode())
    raw_schema = w.register_schema("hydrobench.CanFrame", "hydrobench-can-frame", RAW_LAYOUT.encode())

    # the sink lists signals in DBC file order; cantools sorts multiplexed pages
    file_order = {}
    message = None
    for line in dbc_text.splitlines():
        words = line.split()
        if words[:1] == ["BO_"]:
            message = words[2].rstrip(":")
        elif words[:1] == ["SG_"] and message is not None:
            file_order[(message, words[1])] = len(file_order)

    # per (frame id, extended): (cantools message, channel id, signal plans, mux switch)
    by_key = {}
    for m in db.messages:
        plans = []
        props = []
        meta = {"can_id": id_text(m.frame_id | (int(m.is_extended_frame) << 31))}
        j1939 = m.name in j1939_messages
        meta["j1939_markers"] = "true" if j1939 else "false"
        for s in sorted(m.signals, key=lambda s: file_order.get((m.name, s.name), 0)):
            role = roles.get((m.name, s.name))
            p = SignalPlan(s, role, j1939)
            plans.append(p)
            desc = f"[{p.unit.replace(chr(34), chr(39))}]"
            if role is not None:
                desc += f" role {role['key']} -> column {ROLES[role['key']][0]}"
            props.append(f'"{s.name}":{{"type":["number","null"],"description":"{desc}"}}')
            meta[f"unit.{s.name}"] = p.unit
            if role is not None:
                meta[f"role.{s.name}"] = role["key"]
            if p.mux_ids:
                meta[f"mux.{s.name}"] = str(p.mux_ids[0])
        with_sa = j1939 and m.is_extended_frame
        if with_sa:
            # matched by PGN: each frame's sender goes with its values
            props.append('"source_address":{"type":"integer","description":"J1939 source address of the frame"}')
            meta["j1939_pgn"] = str(pgn(m.frame_id))
        schema = (
            f'{{"type":"object","title":"{m.name}","properties":{{{",".join(props)},'
            '"invalid":{"type":"object","description":"signals whose value is not a '
            'measurement, with why","additionalProperties":{"type":"string","enum":'
            '["error","not_available","out_of_range","unknown_mux"]}}}}'
        )
        sid = w.register_schema(m.name, "jsonschema", schema.encode())
        cid = w.register_channel(f"/decoded/{m.name}", "json", sid, meta)
        switch_name = next((s.name for s in m.signals if s.is_multiplexer), None)
        by_key[(m.frame_id, m.is_extended_frame)] = (m, cid, plans, switch_name, with_sa)
    ev_sid = w.register_schema("hydrobench.Event", "jsonschema", EVENTS_SCHEMA.encode())
    w.register_channel("/events", "json", ev_sid, {})

    ifaces: dict[str, int] = {}
    raw_channel: list[int] = []
    frames_per_iface: list[int] = []
    frames_per_id: dict[tuple[int, int], int] = {}
    values = [0] * len(STATUS)
    error_frames = bus_off = remote_frames = unknown_frames = 0
    unknown_ids: set[int] = set()
    first = last = None
    seq = 0
    flush_t = None
    dumps = json.dumps

    for msg in can.CanutilsLogReader(log_path):
        t_ns = round(msg.timestamp * 1e6) * 1000
        if flush_t is None:
            flush_t = t_ns
        elif t_ns - flush_t >= FLUSH_NS:
            w.flush()
            flush_t = t_ns
        name = msg.channel
        k = ifaces.get(name)
        if k is None:
            k = ifaces[name] = len(ifaces)
            raw_channel.append(
                w.register_channel(
                    f"/can/{name}",
                    "hydrobench-can-frame",
                    raw_schema,
                    {"iface": name, "iface_index": str(k)},
                )
            )
            frames_per_iface.append(0)
        data = bytes(msg.data)
        flags = int(msg.is_extended_id)
        if msg.is_error_frame:
            flags = 32
        elif msg.is_fd:
            flags |= 4 | (8 if msg.bitrate_switch else 0) | (16 if msg.error_state_indicator else 0) | 64
        elif msg.is_remote_frame:
            flags |= 2
        length = msg.dlc if msg.is_remote_frame else len(data)
        payload = b"" if msg.is_remote_frame else data
        raw = msg.arbitration_id.to_bytes(4, "little") + bytes((flags, length, 0, 0)) + payload
        seq += 1
        w.add_message(raw_channel[k], t_ns, raw, t_ns, seq)

        frames_per_iface[k] += 1
        if msg.is_error_frame:
            key = msg.arbitration_id | (1 << 30)
        else:
            key = msg.arbitration_id | (int(msg.is_extended_id) << 31)
        frames_per_id[(k, key)] = frames_per_id.get((k, key), 0) + 1
        first = t_ns if first is None else min(first, t_ns)
        last = t_ns if last is None else max(last, t_ns)
        if msg.is_error_frame:
            error_frames += 1
            bus_off += int(msg.arbitration_id & 0x40 != 0)
            continue
        if msg.is_remote_frame:
            remote_frames += 1
            continue
        entry = by_key.get((msg.arbitration_id, msg.is_extended_id))
        if entry is None:
            unknown_frames += 1
            unknown_ids.add(key)
            continue
        m, cid, plans, switch_name, with_sa = entry
        raws = m.decode(data, decode_choices=False, scaling=False, allow_truncated=True)
        switch = raws.get(switch_name) if switch_name else None
        obj = {}
        invalid = {}
        for p in plans:
            if p.mux_ids is not None and not p.is_mux and switch not in p.mux_ids:
                continue  # on a page the switch did not select
            r = raws.get(p.name)
            if r is None:
                # cut off by a short frame
                obj[p.name] = None
                invalid[p.name] = "error"
                values[ERROR] += 1
                continue
            value = p.sig.conversion.raw_to_scaled(r, False) * p.to_column
            st = p.status(r, value)
            values[st] += 1
            if st == VALID:
                obj[p.name] = value
            elif st == OUT_OF_RANGE:
                # kept as read (a plot shows it), named in `invalid` (the analysis refuses it)
                obj[p.name] = value
                invalid[p.name] = STATUS[st]
            else:
                obj[p.name] = None
                invalid[p.name] = STATUS[st]
        if with_sa:
            obj["source_address"] = msg.arbitration_id & 0xFF
        if invalid:
            obj["invalid"] = invalid
        seq += 1
        w.add_message(cid, t_ns, dumps(obj, separators=(",", ":")).encode(), t_ns, seq)

    names = list(ifaces)
    meta = {
        "frames": str(sum(frames_per_iface)),
        "kernel_drops": "0",
        "error_frames": str(error_frames),
        "bus_off": str(bus_off),
        "remote_frames": str(remote_frames),
        "unknown_id_frames": str(unknown_frames),
        "unknown_ids": ",".join(id_text(k) for k in sorted(unknown_ids)),
        "bad_lines_skipped": "0",
    }
    for i, n in enumerate(frames_per_iface):
        meta[f"frames.{names[i]}"] = str(n)
        meta[f"kernel_drops.{names[i]}"] = "0"
    for (i, key), n in frames_per_id.items():
        meta[f"frames.{names[i]}.{id_text(key)}"] = str(n)
    for s, n in zip(STATUS, values):
        meta[f"values.{s}"] = str(n)
    if first is not None:
        meta["first_frame_ns"] = str(first)
        meta["last_frame_ns"] = str(last)
    w.add_metadata("acquisition", meta)
    w.finish()
    out.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())

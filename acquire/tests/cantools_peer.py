"""The reference of acquire/tests/cantools.rs: decodes payloads with cantools 45.1
(`decode(scaling=True, decode_choices=False)`) and says which status each value should
have by the rules the DBC states (docs/bad-input.md): not finite -> error; J1939 markers
only on J1939 messages (cantools' `protocol == 'j1939'`, from VFrameFormat J1939PG) for
unsigned integer signals of 8/16/24/32 bits (top byte 0xFE error, 0xFF not available) and
2 bits (2 error, 3 not available); outside the DBC's [min|max] -> out_of_range.

stdin: {"dbc": path, "encoding": "utf-8"|"cp1252", "cases": [[message name, hex payload]]}
stdout: one entry per case: {"error": text} when cantools refuses the frame, else
{"values": {signal: number or "nan"/"inf"/"-inf"}, "status": {signal: status}}.
"""
import json
import math
import sys

import cantools
from cantools.database.errors import DecodeError

job = json.load(sys.stdin)
db = cantools.database.load_file(job["dbc"], encoding=job["encoding"], strict=True)
out = []
for name, payload in job["cases"]:
    msg = db.get_message_by_name(name)
    data = bytes.fromhex(payload)
    try:
        scaled = msg.decode(data, decode_choices=False, scaling=True)
        raw = msg.decode(data, decode_choices=False, scaling=False)
    except DecodeError as e:
        out.append({"error": str(e)})
        continue
    values, status = {}, {}
    for sig_name, v in scaled.items():
        sig = msg.get_signal_by_name(sig_name)
        v = float(v)
        values[sig_name] = v if math.isfinite(v) else repr(v)
        r = raw[sig_name]
        s = "valid"
        if not math.isfinite(v):
            s = "error"
        elif msg.protocol == "j1939" and not sig.is_float and not sig.is_signed and (
            sig.length in (8, 16, 24, 32) and (int(r) >> (sig.length - 8)) in (0xFE, 0xFF)
            or sig.length == 2 and int(r) in (2, 3)
        ):
            top = int(r) >> (sig.length - 8) if sig.length > 2 else int(r)
            s = "error" if top in (0xFE, 2) else "not_available"
        elif (
            sig.minimum is not None
            and sig.maximum is not None
            and sig.minimum < sig.maximum
            and not sig.minimum <= v <= sig.maximum
        ):
            s = "out_of_range"
        status[sig_name] = s
    out.append({"values": values, "status": status})
json.dump(out, sys.stdout)

"""A small, independent DBC reader for the vcan harness: message ids, lengths, cycle times and
signal layouts of data/stand.dbc, with encode/decode of physical values. It exists so that the
harness checks the recorder's decoding against arithmetic that is not the recorder's.

Supported: BO_, SG_ (Intel @1 and Motorola @0, signed '-' / unsigned '+', factor/offset,
[min|max], multiplexor 'M' and multiplexed 'mN'), BA_ "GenMsgCycleTime" BO_.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

SG_RE = re.compile(
    r'^\s*SG_\s+(\w+)\s*(M|m\d+)?\s*:\s*(\d+)\|(\d+)@([01])([+-])\s*'
    r'\(\s*([-+0-9.eE]+)\s*,\s*([-+0-9.eE]+)\s*\)\s*'
    r'\[\s*([-+0-9.eE]+)\s*\|\s*([-+0-9.eE]+)\s*\]\s*"([^"]*)"'
)
BO_RE = re.compile(r"^\s*BO_\s+(\d+)\s+(\w+)\s*:\s*(\d+)\s+(\w+)")
CYCLE_RE = re.compile(r'^\s*BA_\s+"GenMsgCycleTime"\s+BO_\s+(\d+)\s+(\d+)\s*;')
CAN_EFF_FLAG = 0x80000000


@dataclass
class Signal:
    """One SG_ line."""

    name: str
    start: int
    length: int
    little_endian: bool
    signed: bool
    factor: float
    offset: float
    minimum: float
    maximum: float
    unit: str
    mux: str | None  # "M" for the multiplexor, "m3" for a signal present when mux == 3

    def _positions(self, nbytes: int) -> list[int]:
        """Bit positions (byte*8 + bit-in-byte, bit 0 = LSB) from the signal's LSB upwards."""
        if self.little_endian:
            return [self.start + i for i in range(self.length)]
        # Motorola: start is the MSB; walk down through the byte, then to the next byte's bit 7.
        bits, pos = [], self.start
        for _ in range(self.length):
            bits.append(pos)
            pos = pos - 1 if pos % 8 else pos + 15
        return list(reversed(bits))

    def decode_raw(self, data: bytes) -> int:
        """The raw integer of this signal in a payload (two's complement when signed)."""
        raw = 0
        for i, pos in enumerate(self._positions(len(data))):
            if pos // 8 >= len(data):
                raise ValueError(f"signal {self.name} bit {pos} beyond {len(data)} bytes")
            raw |= ((data[pos // 8] >> (pos % 8)) & 1) << i
        if self.signed and raw & (1 << (self.length - 1)):
            raw -= 1 << self.length
        return raw

    def decode(self, data: bytes) -> float:
        """Physical value: raw * factor + offset."""
        return self.decode_raw(data) * self.factor + self.offset

    def encode_raw(self, buf: bytearray, raw: int) -> None:
        """Write a raw integer into a payload buffer."""
        raw &= (1 << self.length) - 1
        for i, pos in enumerate(self._positions(len(buf))):
            if raw >> i & 1:
                buf[pos // 8] |= 1 << (pos % 8)
            else:
                buf[pos // 8] &= ~(1 << (pos % 8)) & 0xFF

    def raw_limits(self) -> tuple[int, int]:
        """Smallest and largest raw value the bit field holds."""
        if self.signed:
            return -(1 << (self.length - 1)), (1 << (self.length - 1)) - 1
        return 0, (1 << self.length) - 1


@dataclass
class Message:
    """One BO_ with its signals."""

    frame_id: int  # without CAN_EFF_FLAG
    extended: bool
    name: str
    length: int
    cycle_ms: int | None
    signals: list[Signal] = field(default_factory=list)

    def multiplexor(self) -> Signal | None:
        """The 'M' signal, if the message is multiplexed."""
        return next((s for s in self.signals if s.mux == "M"), None)

    def decode(self, data: bytes) -> dict[str, float]:
        """Every signal present in this payload (multiplexed ones only for their mux value)."""
        mux = self.multiplexor()
        mux_value = mux.decode_raw(data) if mux else None
        out = {}
        for s in self.signals:
            if s.mux and s.mux != "M" and int(s.mux[1:]) != mux_value:
                continue
            out[s.name] = s.decode(data)
        return out


def parse(path: Path) -> dict[int, Message]:
    """Messages of a DBC file by frame id (without the EFF flag)."""
    messages: dict[int, Message] = {}
    cycles: dict[int, int] = {}
    current = None
    for lineno, line in enumerate(Path(path).read_text(errors="replace").splitlines(), 1):
        if m := BO_RE.match(line):
            raw = int(m.group(1))
            current = Message(raw & 0x1FFFFFFF, bool(raw & CAN_EFF_FLAG), m.group(2),
                              int(m.group(3)), None)
            messages[current.frame_id] = current
        elif re.match(r"^\s*SG_\s", line):
            m = SG_RE.match(line)
            if not m or current is None:
                raise ValueError(f"{path}:{lineno}: SG_ line not understood: {line!r}")
            current.signals.append(Signal(
                m.group(1), int(m.group(3)), int(m.group(4)), m.group(5) == "1",
                m.group(6) == "-", float(m.group(7)), float(m.group(8)), float(m.group(9)),
                float(m.group(10)), m.group(11), m.group(2)))
        elif m := CYCLE_RE.match(line):
            cycles[int(m.group(1)) & 0x1FFFFFFF] = int(m.group(2))
        elif not line.startswith((" ", "\t")):
            current = None
    for fid, ms in cycles.items():
        if fid in messages:
            messages[fid].cycle_ms = ms
    return messages

"""candump -l / -L log lines for the vcan harness (an independent reader, not the recorder's).

Line kinds (can-utils lib.c sprint_canframe):
  (1700000000.123456) vcan0 123#DEADBEEF      classic, 3 hex digits = 11-bit id
  (1700000000.123456) vcan0 1ABCDEF0#00       8 hex digits = 29-bit id (EFF)
  (1700000000.123456) vcan0 123#R             RTR (optionally #R<dlc>)
  (1700000000.123456) vcan0 123##1DEADBEEF    CAN FD: one hex digit of flags, then data
  (1700000000.123456) vcan0 20000004#00...    8 digits with CAN_ERR_FLAG set = error frame
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

CAN_EFF_FLAG = 0x80000000
CAN_RTR_FLAG = 0x40000000
CAN_ERR_FLAG = 0x20000000


@dataclass(frozen=True)
class Frame:
    """One frame of a candump log; can_id without flags, flags separately."""

    t_ns: int
    iface: str
    can_id: int
    data: bytes
    extended: bool = False
    rtr: bool = False
    fd: bool = False
    fd_flags: int = 0
    error: bool = False

    def key(self) -> tuple:
        """What two recordings of the same frame must agree on (no timestamp)."""
        return (self.iface, self.can_id, self.extended, self.rtr, self.fd, self.error, self.data)


def parse_line(line: str, lineno: int) -> Frame | None:
    """One log line; None for blank lines. Raises ValueError naming the line number."""
    line = line.strip()
    if not line:
        return None
    try:
        ts, iface, frame = line.split()[:3]
        if not (ts.startswith("(") and ts.endswith(")")):
            raise ValueError(f"timestamp {ts!r} not in parentheses")
        sec, frac = ts[1:-1].split(".")
        t_ns = int(sec) * 1_000_000_000 + int(frac.ljust(9, "0")[:9])
        ident, rest = frame.split("#", 1)
        raw = int(ident, 16)
        extended = len(ident) == 8 and not raw & CAN_ERR_FLAG
        error = len(ident) == 8 and bool(raw & CAN_ERR_FLAG)
        can_id = raw & (0x1FFFFFFF if len(ident) == 8 else 0x7FF)
        if rest.startswith("#"):
            flags = int(rest[1], 16)
            return Frame(t_ns, iface, can_id, bytes.fromhex(rest[2:]), extended, fd=True,
                         fd_flags=flags)
        if rest[:1] in ("R", "r"):
            return Frame(t_ns, iface, can_id, b"", extended, rtr=True)
        return Frame(t_ns, iface, can_id, bytes.fromhex(rest), extended, error=error)
    except (ValueError, IndexError) as e:
        raise ValueError(f"candump line {lineno}: {line!r}: {e}") from e


def read(path: Path) -> list[Frame]:
    """Every frame of a candump log file, in file order (DROPCOUNT lines are skipped)."""
    out = []
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        if line.startswith("DROPCOUNT"):
            continue
        f = parse_line(line, n)
        if f is not None:
            out.append(f)
    return out


def total_drops(path: Path) -> int:
    """The last 'total drops N' of candump -d's DROPCOUNT lines (0 when there is none):
    DROPCOUNT: dropped 3 CAN frames on 'vcan0' socket (total drops 3)"""
    total = 0
    for line in Path(path).read_text().splitlines():
        if line.startswith("DROPCOUNT") and "total drops" in line:
            total = int(line.rsplit("total drops", 1)[1].strip(" )"))
    return total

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


CHECKS = {
    "smoke": check_smoke,
}
NEEDS_RECORDER = set()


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
            s.check(rc == "0", f"guest half exited {rc} (124 = time limit) after "
                    f"{float(span[1]) - float(span[0]):.1f} s")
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

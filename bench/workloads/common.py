"""What a workload module gives the harness (bench/harness.py).

Each workload is a module bench/workloads/<name>.py with:

    TITLE: str                                   one line for the table
    def prepare(ctx: Context) -> None            generate the inputs in ctx.work, deterministically;
                                                 skip work whose inputs are already there
    def contenders(ctx: Context) -> list[Contender]
    def check(ctx: Context, outs: dict[str, Path]) -> list[str]
                                                 compares what the contenders computed (outs maps
                                                 Contender.name -> its out file); returns the
                                                 differences found, [] when they computed the same
    def notes(ctx: Context, medians: dict[str, float]) -> list[str]   (optional)
                                                 extra lines for the report (frames/s, buses, ...)
    TARGET_RATIO: float                          (optional) the issue's target for every peer's
                                                 median / hydrobench's median (import 50, analyse
                                                 20, model 100); the harness says met or not met

The harness runs every contender ctx.runs times, each as its own process, and measures its wall
time and peak resident memory (GNU time). A contender whose work is too short for a process
(the model: milliseconds against Python's start-up) sets timing="reported": it repeats the work
in-process and writes {"seconds": <median seconds of one repetition>, ...} into its out file
(JSON), and the harness takes that figure instead of the wall time.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path


@dataclasses.dataclass
class Context:
    repo: Path  # the repository root
    work: Path  # bench/work/<workload>/, created by the harness
    python: Path  # the venv's python (the peers run with it)
    target: Path  # cargo's release directory (target/release or $CARGO_TARGET_DIR/release)
    runs: int  # repetitions per contender
    quick: bool  # small inputs: a smoke run of the harness, not a measurement

    def bin(self, name: str) -> Path:
        """A release binary (hydrobench, hydrobench-acquire) or example (examples/<name>)."""
        path = self.target / name
        if not path.exists():
            path = self.target / "examples" / name
        return path


@dataclasses.dataclass
class Contender:
    name: str  # "hydrobench", "python-can+cantools+mcap", "scipy Radau", ...
    argv: list[str]
    out: Path  # what it writes (MCAP, JSON); removed before each run
    hydrobench: bool = False  # the reference of the peer/hydrobench ratio in its group
    group: str = ""  # contenders compared with each other (one case of a workload)
    timing: str = "wall"  # "wall" or "reported" (see above)
    env: dict[str, str] | None = None

"""Runs the benchmark workloads: hydrobench and its Python peers on the same generated inputs.

Every contender runs as its own process, `--runs` times, interleaved with the others so that
the machine's drift hits all of them alike; the harness measures wall time and peak resident
memory (GNU time), checks after the first round that the contenders computed the same answers
(a benchmark of different work is worthless: the harness stops there when they do not), and
prints medians, the peer/hydrobench ratio and peak memory. `--write BENCHMARKS.md` puts the
table and the machine it ran on between the file's result markers.

    bench/run                       # every workload, 3 runs each (bench/run builds first)
    bench/run --only model_solve --runs 5
    bench/run --quick               # small inputs: checks the harness, measures nothing
    bench/run --runs 5 --peer-runs 2   # fewer runs of the peers that take minutes
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import importlib
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from workloads.common import Context, Contender  # noqa: E402

# The order: import, analyse, model, report.
WORKLOADS = ["import_log", "analyse_hour", "model_solve", "report_demo", "catalog_runs", "diagnose_demo", "design_cycles"]
BEGIN = "<!-- bench:results -->"
END = "<!-- /bench:results -->"


@dataclasses.dataclass
class Measured:
    contender: Contender
    seconds: list[float] = dataclasses.field(default_factory=list)
    peak_rss: list[int] = dataclasses.field(default_factory=list)  # bytes

    @property
    def median(self) -> float:
        return statistics.median(self.seconds)


@dataclasses.dataclass
class Outcome:
    name: str
    title: str
    measured: list[Measured]
    problems: list[str]
    notes: list[str]


class BenchError(Exception):
    pass


# Peak memory comes from GNU time's wait4 on the contender, a child of the small `time`
# process: a child forked from this Python process would count Python's own ~25 MiB, because
# Linux carries the high-water mark of the forked image across exec.
GNU_TIME = "/usr/bin/time"


def run_once(c: Contender, log: Path) -> tuple[float, int]:
    """One run of one contender: (seconds, peak RSS in bytes)."""
    if c.out.is_dir():
        shutil.rmtree(c.out)
    elif c.out.exists():
        c.out.unlink()
    env = dict(os.environ, **(c.env or {}))
    rss_file = log.with_suffix(".maxrss")
    argv = [GNU_TIME, "-f", "%M", "-o", str(rss_file), *map(str, c.argv)]
    with open(log, "wb") as sink:
        start = time.perf_counter()
        code = subprocess.run(argv, stdout=sink, stderr=subprocess.STDOUT, env=env).returncode
        wall = time.perf_counter() - start
    if code != 0:
        tail = log.read_text(errors="replace").splitlines()[-20:]
        raise BenchError(
            f"{c.name} exited with {code}: {' '.join(map(str, c.argv))}\n  " + "\n  ".join(tail)
        )
    if not c.out.exists():
        raise BenchError(f"{c.name} wrote no {c.out}")
    seconds = wall
    if c.timing == "reported":
        try:
            seconds = float(json.loads(c.out.read_text())["seconds"])
        except (ValueError, KeyError, TypeError) as e:
            raise BenchError(f"{c.name}: {c.out} has no reported \"seconds\": {e}") from e
    # GNU time's %M: the maximum resident set size in KiB
    return seconds, int(rss_file.read_text().split()[-1]) * 1024


def run_workload(name: str, args: argparse.Namespace, repo: Path, target: Path) -> Outcome:
    module = importlib.import_module(f"workloads.{name}")
    work = repo / "bench" / "work" / ("quick" if args.quick else "full") / name
    work.mkdir(parents=True, exist_ok=True)
    ctx = Context(
        repo=repo,
        work=work,
        python=Path(sys.executable),
        target=target,
        runs=args.runs,
        quick=args.quick,
    )
    print(f"\n== {name}: {module.TITLE}", flush=True)
    start = time.perf_counter()
    module.prepare(ctx)
    print(f"   inputs ready ({time.perf_counter() - start:.1f} s)", flush=True)
    contenders = module.contenders(ctx)
    measured = [Measured(c) for c in contenders]
    logs = work / "logs"
    logs.mkdir(exist_ok=True)
    problems: list[str] = []
    for round_ in range(args.runs):
        for m in measured:
            if not m.contender.hydrobench and round_ >= args.peer_runs:
                continue
            log = logs / f"{m.contender.name.replace('/', '_').replace(' ', '_')}.log"
            seconds, rss = run_once(m.contender, log)
            m.seconds.append(seconds)
            m.peak_rss.append(rss)
            print(
                f"   run {round_ + 1}  {m.contender.name:<34} {seconds:10.4f} s"
                f"  {rss / 2**20:8.1f} MiB",
                flush=True,
            )
        if round_ == 0:
            problems = module.check(ctx, {m.contender.name: m.contender.out for m in measured})
            if problems:
                print("   ANSWERS CHECK FAILED:", flush=True)
                for p in problems:
                    print(f"     {p}", flush=True)
                break
            print("   answers agree", flush=True)
    medians = {m.contender.name: m.median for m in measured}
    notes = module.notes(ctx, medians) if hasattr(module, "notes") and not problems else []
    target_ratio = getattr(module, "TARGET_RATIO", None)
    if target_ratio and not problems and not args.quick:  # small inputs measure nothing
        for m in measured:
            reference = reference_of(m, measured)
            if reference and m is not reference:
                r = m.median / reference.median
                verdict = "met" if r >= target_ratio else "NOT met"
                notes.append(
                    f"{m.contender.name} takes {r:.1f}x hydrobench's time "
                    f"(target {target_ratio:g}x: {verdict})"
                )
    return Outcome(name, module.TITLE, measured, problems, notes)


def reference_of(m: Measured, measured: list[Measured]) -> Measured | None:
    """The hydrobench contender of m's group: the denominator of m's ratio."""
    return next(
        (r for r in measured if r.contender.hydrobench and r.contender.group == m.contender.group),
        None,
    )


def ratio(m: Measured, reference: Measured | None) -> str:
    if reference is None or m is reference:
        return ""
    return f"{m.median / reference.median:.1f}x"


def table(outcomes: list[Outcome], runs: int, peer_runs: int) -> list[str]:
    lines = [
        f"| workload | contender | median [s] | min-max [s] | peak RSS [MiB] | time / hydrobench |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for o in outcomes:
        for m in o.measured:
            reference = reference_of(m, o.measured)
            lines.append(
                f"| {o.name} | {m.contender.name} | {fmt(m.median)} | "
                f"{fmt(min(m.seconds))}-{fmt(max(m.seconds))} | "
                f"{max(m.peak_rss) / 2**20:.1f} | {ratio(m, reference)} |"
            )
    lines.append("")
    peers = f" ({peer_runs} for the peers)" if peer_runs != runs else ""
    lines.append(f"Medians over {runs} runs{peers}; peak RSS is the largest of the runs.")
    for o in outcomes:
        if o.problems:
            lines.append(f"- **{o.name}: the answers check failed** (nothing was timed further):")
            lines += [f"  - {p}" for p in o.problems]
        for n in o.notes:
            lines.append(f"- {o.name}: {n}")
    return lines


def fmt(seconds: float) -> str:
    if seconds >= 10:
        return f"{seconds:.1f}"
    if seconds >= 0.1:
        return f"{seconds:.2f}"
    return f"{seconds:.3g}"


def machine(repo: Path) -> list[str]:
    def out(*argv: str) -> str:
        try:
            return subprocess.run(argv, capture_output=True, text=True, check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return "?"

    cpu = next(
        (line.split(":", 1)[1].strip() for line in out("lscpu").splitlines()
         if line.startswith("Model name")),
        platform.processor() or "?",
    )
    mem = next(
        (line.split()[1] for line in Path("/proc/meminfo").read_text().splitlines()
         if line.startswith("MemTotal")),
        "0",
    )
    commit = out("git", "-C", str(repo), "rev-parse", "--short", "HEAD")
    peers = out(sys.executable, "-m", "pip", "freeze")
    wanted = ("python-can", "cantools", "mcap", "numpy", "pandas", "scipy")
    versions = ", ".join(
        line for line in peers.splitlines() if line.split("==")[0].lower() in wanted
    )
    return [
        f"- date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, "
        f"commit {commit}",
        f"- CPU: {cpu}, {os.cpu_count()} cores; RAM {int(mem) / 2**20:.0f} GiB; "
        f"kernel {platform.release()}; load average at start {os.getloadavg()[0]:.2f}",
        f"- {out('rustc', '-V')}; Python {platform.python_version()}; peers: {versions}",
    ]


def write_markdown(path: Path, block: list[str]) -> None:
    text = path.read_text() if path.exists() else f"# Benchmarks\n\n{BEGIN}\n{END}\n"
    if BEGIN not in text or END not in text:
        raise BenchError(f"{path} has no {BEGIN} ... {END} markers")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    path.write_text(head + BEGIN + "\n" + "\n".join(block) + "\n" + END + tail)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="runs per contender (default 3)")
    parser.add_argument(
        "--peer-runs",
        type=int,
        help="runs per peer when fewer than --runs (the 10 M-frame Python import takes minutes)",
    )
    parser.add_argument("--only", nargs="+", choices=WORKLOADS, help="these workloads only")
    parser.add_argument("--quick", action="store_true", help="small inputs (a smoke run)")
    parser.add_argument("--target", type=Path, help="cargo's release dir (default target/release)")
    parser.add_argument("--write", type=Path, help="put the results into this markdown file")
    args = parser.parse_args()
    if args.runs < 1:
        parser.error("--runs must be at least 1")
    if args.peer_runs is None:
        args.peer_runs = args.runs
    if not 1 <= args.peer_runs <= args.runs:
        parser.error("--peer-runs must be between 1 and --runs")
    if args.write and (args.only or args.quick):
        parser.error("--write records a full measurement: not with --only or --quick")
    repo = Path(__file__).resolve().parent.parent
    target = args.target or Path(os.environ.get("CARGO_TARGET_DIR", repo / "target")) / "release"
    if not os.access(GNU_TIME, os.X_OK):
        print(f"bench: {GNU_TIME} is missing (Debian package `time`; bench/run installs it)",
              file=sys.stderr)
        return 2
    if not (target / "hydrobench").exists():
        print(f"bench: no release build in {target} (bench/run builds it)", file=sys.stderr)
        return 2
    header = machine(repo)
    outcomes: list[Outcome] = []
    try:
        for name in args.only or WORKLOADS:
            outcomes.append(run_workload(name, args, repo, target))
    except BenchError as e:
        print(f"bench: {e}", file=sys.stderr)
        return 2
    block = header + [""] + table(outcomes, args.runs, args.peer_runs)
    print("\n" + "\n".join(block))
    results = repo / "bench" / "work" / "results.md"
    results.write_text("\n".join(block) + "\n")
    if args.write:
        write_markdown(args.write, block)
        print(f"bench: wrote {args.write}")
    return 1 if any(o.problems for o in outcomes) else 0


if __name__ == "__main__":
    sys.exit(main())

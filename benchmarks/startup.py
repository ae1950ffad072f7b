"""Start-up time of the command line, side by side with the bare scientific imports.

    python benchmarks/startup.py [-n 7] [--before OTHER/src] [--json]

Measures the wall time of whole processes (start to exit), the median of ``n`` runs each,
the commands taken in turn so that a change in the machine's load affects all alike:

- (a) ``python -c "import numba, xarray, h5netcdf"``: the bare imports;
- (b) ``tetherdyn run stationkeep --set run.duration=20 --out TMP.nc --quiet``: a 20-s run,
  0.02 s of it the physics, the rest start-up and writing the results file;
- (c) ``tetherdyn --help``;
- (d) ``tetherdyn show deploy``;
- (e) ``tetherdyn scenarios`` and (f) ``tetherdyn equilibrium --length 10km``;

and prints the ratio (b)/(a) (target: at most 1.5).  The CLI runs from the ``src`` folder of
this checkout; ``--before DIR`` also runs (b)-(f) from the package in ``DIR`` (another
checkout's ``src``), in the same rounds, for a before/after comparison.  Every command is run
once first (numba's on-disk cache warm); a command that fails stops the benchmark.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
BARE = "import numba, xarray, h5netcdf"
CLI = "import sys; from tetherdyn.cli import main; sys.argv[0] = 'tetherdyn'; main()"


def commands(out: Path) -> dict[str, list[str]]:
    """Label -> arguments of ``tetherdyn`` (the bare imports are separate)."""
    return {
        "run stationkeep 20 s": [
            "run",
            "stationkeep",
            "--set",
            "run.duration=20",
            "--out",
            str(out),
            "--quiet",
        ],
        "--help": ["--help"],
        "show deploy": ["show", "deploy"],
        "scenarios": ["scenarios"],
        "equilibrium --length 10km": ["equilibrium", "--length", "10km"],
    }


def _timed(argv: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall time and CPU time (user + system) in s of one process, start to exit."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    elapsed = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.exit(f"startup: {' '.join(argv[2:])} failed ({proc.returncode}): {proc.stderr!r}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return elapsed, cpu


@dataclass
class Row:
    """One command: wall and CPU times (s) of its runs."""

    command: str
    source: str  # "this", "before" or "-" (the bare imports)
    wall_s: list[float] = field(default_factory=list)
    cpu_s: list[float] = field(default_factory=list)

    @property
    def wall(self) -> float:
        return statistics.median(self.wall_s)

    @property
    def cpu(self) -> float:
        return statistics.median(self.cpu_s)


def measure(n: int, before: Path | None) -> list[Row]:
    """The rows, the bare imports first; every command ``n`` times, in rounds."""
    tmp = Path(tempfile.mkdtemp(prefix="tetherdyn-startup-"))
    base_env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    cases: list[tuple[Row, list[str], dict[str, str]]] = [
        (Row("bare: " + BARE, "-"), [sys.executable, "-c", BARE], base_env)
    ]
    sources = [("this", SRC)] + ([("before", before)] if before is not None else [])
    for tag, src in sources:
        env = {**base_env, "PYTHONPATH": str(src)}
        for label, args in commands(tmp / f"{tag}.nc").items():
            cases.append((Row(f"tetherdyn {label}", tag), [sys.executable, "-c", CLI, *args], env))
    for _, argv, env in cases:  # warm-up: numba's cache, the file-system cache
        _timed(argv, env)
    for _ in range(n):
        for row, argv, env in cases:
            wall, cpu = _timed(argv, env)
            row.wall_s.append(wall)
            row.cpu_s.append(cpu)
    return [row for row, _, _ in cases]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=7, help="runs per command (median)")
    parser.add_argument("--before", type=Path, help="another checkout's src folder to compare")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = parser.parse_args()
    if args.n < 1:
        parser.error("-n must be at least 1")
    rows = measure(args.n, args.before)
    bare = rows[0]
    runs = [r for r in rows if r.command == "tetherdyn run stationkeep 20 s"]
    ratios = {r.source: {"wall": r.wall / bare.wall, "cpu": r.cpu / bare.cpu} for r in runs}
    if args.json:
        out = [{**asdict(r), "wall_median_s": r.wall, "cpu_median_s": r.cpu} for r in rows]
        print(json.dumps({"n": args.n, "rows": out, "run_over_bare": ratios}, indent=1))
        return
    print(f"{args.n} processes per command, start to exit: median wall and CPU (user + system)\n")
    print("| command | source | wall (s) | wall min..max (s) | CPU (s) |")
    print("|---|---|---:|---:|---:|")
    for r in rows:
        print(
            f"| `{r.command}` | {r.source} | {r.wall:.2f} | "
            f"{min(r.wall_s):.2f}..{max(r.wall_s):.2f} | {r.cpu:.2f} |"
        )
    print()
    for tag, ratio in ratios.items():
        verdict = "met" if max(ratio.values()) <= 1.5 else "not met"
        print(
            f"({tag}) run / bare imports: wall {ratio['wall']:.2f}, CPU {ratio['cpu']:.2f}"
            f"  (target <= 1.5: {verdict})"
        )


if __name__ == "__main__":
    main()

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
import statistics
import subprocess
import sys
import tempfile
import time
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


def _timed(argv: list[str], env: dict[str, str]) -> float:
    """Wall time (s) of one process, start to exit."""
    t0 = time.perf_counter()
    proc = subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"startup: {' '.join(argv[2:])} failed ({proc.returncode}): {proc.stderr!r}")
    return elapsed


def measure(n: int, before: Path | None) -> list[dict[str, object]]:
    """Rows: label, source (``this`` / ``before`` / ``-``), times (s), median (s)."""
    tmp = Path(tempfile.mkdtemp(prefix="tetherdyn-startup-"))
    cases: list[tuple[str, str, list[str], dict[str, str]]] = []
    base_env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    cases.append(("bare: " + BARE, "-", [sys.executable, "-c", BARE], base_env))
    sources = [("this", SRC)] + ([("before", before)] if before is not None else [])
    for tag, src in sources:
        env = {**base_env, "PYTHONPATH": str(src)}
        for label, args in commands(tmp / f"{tag}.nc").items():
            cases.append((f"tetherdyn {label}", tag, [sys.executable, "-c", CLI, *args], env))
    for _, _, argv, env in cases:  # warm-up: numba cache, file-system caches
        _timed(argv, env)
    times: list[list[float]] = [[] for _ in cases]
    for _ in range(n):
        for i, (_, _, argv, env) in enumerate(cases):
            times[i].append(_timed(argv, env))
    return [
        {"command": label, "source": tag, "times_s": t, "median_s": statistics.median(t)}
        for (label, tag, _, _), t in zip(cases, times, strict=True)
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=7, help="runs per command (median)")
    parser.add_argument("--before", type=Path, help="another checkout's src folder to compare")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = parser.parse_args()
    if args.n < 1:
        parser.error("-n must be at least 1")
    rows = measure(args.n, args.before)
    bare = float(rows[0]["median_s"])  # type: ignore[arg-type]
    ratios = {
        str(r["source"]): float(r["median_s"]) / bare  # type: ignore[arg-type]
        for r in rows
        if r["command"] == "tetherdyn run stationkeep 20 s"
    }
    if args.json:
        print(json.dumps({"rows": rows, "run_over_bare": ratios}, indent=1))
        return
    print(f"median of {args.n} processes each, wall time start to exit (s)\n")
    print("| command | source | median (s) | min (s) | max (s) |")
    print("|---|---|---:|---:|---:|")
    for r in rows:
        t = r["times_s"]
        print(
            f"| `{r['command']}` | {r['source']} | {r['median_s']:.2f} | "
            f"{min(t):.2f} | {max(t):.2f} |"  # type: ignore[type-var]
        )
    print()
    for tag, ratio in ratios.items():
        verdict = "met" if ratio <= 1.5 else "not met"
        print(f"({tag}) run / bare imports = {ratio:.2f}  (target <= 1.5: {verdict})")


if __name__ == "__main__":
    main()

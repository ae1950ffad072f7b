"""Campaign throughput (cases per minute) of a fixed sweep for 1 and 2 local workers.

    .venv/bin/python examples/sweeps/throughput.py [--file deploy_gain_study.toml] [--repeat 3]

For reference it first runs the same cases one after another in this process (no Dask).
Each Dask measurement is a fresh ``LocalCluster`` and a fresh output folder; "computing"
is from the first submission to the last result, "in all" is the whole ``sweep()`` call
(building the cases, starting and stopping the cluster) but writing the files.

Other programs on the machine distort the numbers, so each measurement also records the
CPU that the rest of the machine used meanwhile (``/proc/stat`` less this process and its
children) and is repeated, up to ``--tries`` times, while that exceeds ``--max-other``
cores.  Prints a Markdown table: medians over the repeats.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from tetherdyn.sweep import build_cases, read_sweep, run_case, sweep

HERE = Path(__file__).resolve().parent


def _busy() -> float:
    """CPU seconds used so far by the whole machine (all cores)."""
    with open("/proc/stat") as fh:
        v = [int(x) for x in fh.readline().split()[1:8]]
    return (sum(v) - v[3] - v[4]) / os.sysconf("SC_CLK_TCK")


def _own() -> float:
    """CPU seconds of this process and its finished children (the cluster's workers)."""
    a = resource.getrusage(resource.RUSAGE_SELF)
    b = resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def measure(fn: Callable[[], float], max_other: float, tries: int) -> tuple[float, float]:
    """``fn()`` -> a rate, with the cores the rest of the machine used meanwhile."""
    for _ in range(tries):
        busy, own, t = _busy(), _own(), time.perf_counter()
        rate = fn()
        wall = time.perf_counter() - t
        other = max(0.0, (_busy() - busy) - (_own() - own)) / wall
        if other <= max_other:
            break
        time.sleep(5)
    return rate, other


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--file", type=Path, default=HERE / "deploy_gain_study.toml")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--max-other", type=float, default=0.1, help="cores used by others")
    ap.add_argument("--tries", type=int, default=5)
    args = ap.parse_args()
    spec = read_sweep(args.file)
    cases = build_cases(spec)
    run_case(cases[0].data)  # load the compiled kernels once

    def serial() -> float:
        t0 = time.perf_counter()
        for case in cases:
            run_case(case.data)
        return len(cases) / (time.perf_counter() - t0) * 60

    rows = []
    rate, other = measure(serial, args.max_other, args.tries)
    rows.append(("serial, in one process (no Dask)", f"{rate:.0f}", "–", f"{other:.2f}"))
    for n in args.workers:
        compute, total, others = [], [], []
        for _ in range(args.repeat):
            kept: dict[str, float] = {}

            def campaign(n: int = n, kept: dict[str, float] = kept) -> float:
                with tempfile.TemporaryDirectory() as tmp:
                    ds = sweep(spec, tmp, workers=n, progress=False)
                kept["total"] = len(cases) / ds.attrs["call_wall_time_s"] * 60
                return float(ds.attrs["cases_per_minute"])

            rate, other = measure(campaign, args.max_other, args.tries)
            compute.append(rate)
            total.append(kept["total"])
            others.append(other)
        label = f"Dask LocalCluster, {n} worker{'s' if n > 1 else ''}"
        rows.append(
            (
                label,
                f"{statistics.median(compute):.0f}",
                f"{statistics.median(total):.0f}",
                f"{max(others):.2f}",
            )
        )
    print(f"campaign: {args.file.name}, {len(cases)} cases ({spec.mode}), base {spec.base}")
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores")
    print()
    print("| | cases/min, computing | cases/min, in all | cores used by others meanwhile |")
    print("|---|---:|---:|---:|")
    for row in rows:
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()

"""Campaign throughput (cases per minute) of a fixed sweep for 1 and 2 local workers.

    .venv/bin/python examples/sweeps/throughput.py [--file deploy_gain_study.toml] [--repeat 3]

For reference it first runs the same cases one after another in this process (no Dask).
Each Dask measurement is a fresh ``LocalCluster`` and a fresh output folder; "computing"
is from the first submission to the last result, "in all" is the whole ``sweep()`` call
(building the cases, starting and stopping the cluster, writing the files).  Prints a
Markdown table (medians over the repeats).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

from tetherdyn.sweep import build_cases, read_sweep, run_case, sweep

HERE = Path(__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--file", type=Path, default=HERE / "deploy_gain_study.toml")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    spec = read_sweep(args.file)
    cases = build_cases(spec)
    load0 = os.getloadavg()[0]
    run_case(cases[0].data)  # load the compiled kernels once
    t0 = time.perf_counter()
    for case in cases:
        run_case(case.data)
    serial = len(cases) / (time.perf_counter() - t0) * 60
    rows = [("serial, in process (no Dask)", f"{serial:.0f}", "–")]
    for n in args.workers:
        compute, total = [], []
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory() as tmp:
                ds = sweep(spec, tmp, workers=n, progress=False)
            compute.append(ds.attrs["cases_per_minute"])
            total.append(len(cases) / ds.attrs["call_wall_time_s"] * 60)
        label = f"Dask LocalCluster, {n} worker{'s' if n > 1 else ''}"
        rows.append((label, f"{statistics.median(compute):.0f}", f"{statistics.median(total):.0f}"))
    print(f"campaign: {args.file.name}, {len(cases)} cases ({spec.mode}), base {spec.base}")
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {load0:.1f} before / {os.getloadavg()[0]:.1f} after"
    )
    print()
    print("| | cases/min, computing | cases/min, in all |")
    print("|---|---:|---:|")
    for label, a, b in rows:
        print(f"| {label} | {a} | {b} |")


if __name__ == "__main__":
    main()

"""Cost of the transverse-mode analysis against the node count (``tetherdyn modes``).

Each case runs in a fresh process (its peak RSS is its own): the linearised model of
:func:`tetherdyn.physics.modes.linear_model` on the paper's mesh (dx = 250 m) and on the
refined meshes of the continuum extrapolation (dx / 2, dx / 4, dx / 8), solved by
:func:`tetherdyn.physics.modes.linearized_modes` with the sparse solver (shift-invert
Arnoldi) and, up to ``--dense-max-nodes``, with the dense companion-form reference, one
BLAS thread each (``OPENBLAS_NUM_THREADS=1``; on a shared machine threaded BLAS makes the
dense times meaningless).  A warm-up solve on a small mesh first loads numba's cache, so
the times are those of the analysis alone; wall and CPU (process) time are both given.
Then the whole command ``tetherdyn modes --length L --count 5 --json`` as a user runs it,
after one unmeasured run that fills numba's cache if the sources changed (simulated spectrum, uniform string, mesh and four-level continuum eigenvalues; process
wall time, CPU time and peak RSS).  Prints Markdown tables.

    python benchmarks/modes_scaling.py [--lengths-km 10 20 50 100] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

DX_M = 250.0
REFINE = (1, 2, 4, 8)
COUNT = 5


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def case(length_m: float, dx_m: float, method: str, repeats: int) -> dict[str, float]:
    """One solve (median of ``repeats``) in this process: times in s, RSS in MB."""
    from tetherdyn import SystemParameters
    from tetherdyn.physics.modes import linear_model, linearized_modes

    params = SystemParameters()
    s = params.scaling
    sys_ = params.dimensionless()
    length, dx = length_m / s.length, dx_m / s.length
    linearized_modes(2e3 / s.length, 250.0 / s.length, sys_, 2, method)  # warm-up
    rss_before = _peak_rss_mb()
    model_times, solve_times, cpu_times = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        model = linear_model(length, dx, sys_)
        t1, c1 = time.perf_counter(), time.process_time()
        modes = linearized_modes(length, dx, sys_, COUNT, method)
        t2, c2 = time.perf_counter(), time.process_time()
        model_times.append(t1 - t0)
        solve_times.append(t2 - t1)
        cpu_times.append(c2 - c1)
    return {
        "nodes": model.m + 1,
        "model_s": statistics.median(model_times),
        "modes_s": statistics.median(solve_times),
        "modes_cpu_s": statistics.median(cpu_times),
        "rss_before_mb": rss_before,
        "rss_peak_mb": _peak_rss_mb(),
        "mode1": float(modes.transverse[0]),
        "libration": modes.libration,
        "method": modes.method,
    }


def run_case(length_m: float, dx_m: float, method: str, repeats: int) -> dict[str, float]:
    cmd = [sys.executable, __file__, "--case", str(length_m), str(dx_m), method, str(repeats)]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
    return json.loads(out.strip().splitlines()[-1])


def run_cli(length_km: float) -> tuple[float, float, float]:
    """Wall time, CPU time (s) and peak RSS (MB) of ``tetherdyn modes`` (its own process)."""
    exe = str(Path(sys.executable).with_name("tetherdyn"))
    probe = (
        "import resource, subprocess, sys, time; t = time.perf_counter(); "
        "subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL); "
        "u = resource.getrusage(resource.RUSAGE_CHILDREN); "
        "print(time.perf_counter() - t, u.ru_utime + u.ru_stime, u.ru_maxrss / 1024.0)"
    )
    cmd = [sys.executable, "-c", probe, exe, "modes"]
    cmd += ["--length", f"{length_km:g}km", "--count", str(COUNT), "--json"]
    wall, cpu, rss = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.split()
    return float(wall), float(cpu), float(rss)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lengths-km", type=float, nargs="+", default=[10.0, 20.0, 50.0, 100.0])
    ap.add_argument("--repeats", type=int, default=3, help="solves per case (median)")
    ap.add_argument("--dense-max-nodes", type=int, default=320)
    ap.add_argument("--cli-lengths-km", type=float, nargs="*", default=[10.0, 50.0, 100.0])
    ap.add_argument("--cli-repeats", type=int, default=3)
    ap.add_argument("--case", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:
        length_m, dx_m, method, repeats = args.case
        print(json.dumps(case(float(length_m), float(dx_m), method, int(repeats))))
        return

    print(f"load average at the start: {os.getloadavg()[0]:.2f} (cores: {os.cpu_count()})\n")
    print(
        "| length (km) | dx (m) | nodes | method | model (s) | modes (s) | modes CPU (s) "
        "| peak RSS (MB) | RSS before (MB) | mode 1 / Omega |"
    )
    print("|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|")
    for length_km in args.lengths_km:
        for refine in REFINE:
            dx_m = DX_M / refine
            nodes = int(length_km * 1e3 / dx_m)
            methods = ["sparse"] + (["dense"] if nodes <= args.dense_max_nodes else [])
            for method in methods:
                repeats = args.repeats if method == "sparse" else 1
                r = run_case(length_km * 1e3, dx_m, method, repeats)
                print(
                    f"| {length_km:g} | {dx_m:g} | {r['nodes']} | {r['method']} "
                    f"| {r['model_s']:.4f} | {r['modes_s']:.4f} | {r['modes_cpu_s']:.4f} "
                    f"| {r['rss_peak_mb']:.0f} "
                    f"| {r['rss_before_mb']:.0f} | {r['mode1']:.9f} |",
                    flush=True,
                )
    if args.cli_lengths_km:
        run_cli(args.cli_lengths_km[0])  # unmeasured: compiles the kernels after an edit
        print(f"\n`tetherdyn modes --length L --count {COUNT} --json`, {args.cli_repeats} runs:\n")
        print(
            "| length (km) | wall (s, median) | wall (s, min-max) | CPU (s, median) | peak RSS (MB) |"
        )
        print("|---:|---:|---:|---:|---:|")
        for length_km in args.cli_lengths_km:
            runs = [run_cli(length_km) for _ in range(args.cli_repeats)]
            walls = [w for w, _, _ in runs]
            cpu = statistics.median(c for _, c, _ in runs)
            print(
                f"| {length_km:g} | {statistics.median(walls):.1f} "
                f"| {min(walls):.1f}-{max(walls):.1f} | {cpu:.1f} "
                f"| {max(r for _, _, r in runs):.0f} |",
                flush=True,
            )
    print(f"\nload average at the end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()

"""One benchmark case in a fresh process; prints one JSON line.

Usage: python benchmarks/case.py SCENARIO SCHEME DT [key=value ...]
Measures the time from process start to the first completed output interval (start-up,
imports, numba cache load or JIT, first steps), the run's wall time, node updates and the
peak resident memory, and writes the results file to measure its size.
"""

from __future__ import annotations

import json
import os
import resource
import sys
import tempfile
import time

T_START = time.perf_counter()

from tetherdyn.config import load_scenario  # noqa: E402
from tetherdyn.results import save  # noqa: E402
from tetherdyn.simulate import simulate  # noqa: E402


def main() -> None:
    name, scheme, dt, *extra = sys.argv[1:]
    overrides = [f'numerics.scheme="{scheme}"', f"numerics.dt={dt}", *extra]
    scenario = load_scenario(name, overrides)
    first: list[float] = []

    def progress(t: float, total: float) -> None:
        if not first:
            first.append(time.perf_counter() - T_START)

    result = simulate(scenario, progress=progress)
    with tempfile.TemporaryDirectory() as tmp:
        path = save(result, os.path.join(tmp, "run.nc"))
        size = os.path.getsize(path)
    rss_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    out = {
        "scenario": name,
        "scheme": scheme,
        "dt_s": float(dt),
        "simulated_s": scenario.run.duration,
        "wall_s": result.attrs["wall_time_s"],
        "steps": result.attrs["steps"],
        "node_updates": result.attrs["node_updates"],
        "first_output_s": first[0] if first else float("nan"),
        "peak_rss_mb": rss_kib / 1024.0,
        "file_mb": size / 1e6,
        "status": result.status,
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()

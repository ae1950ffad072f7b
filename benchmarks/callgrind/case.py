"""Instruction count of the stepping between simulated times T1 and T2 (callgrind).

Usage (under valgrind, through run.sh): python case.py LIB SCENARIO SCHEME DT T1 T2 [key=value ...]

``LIB`` is the shared library built from ``cgctl.c`` (callgrind's client requests; ``-`` runs
the case without them, to warm the numba cache). The counts are zeroed and instrumentation
switched on at the first output at or after T1 (the progress callback) and dumped at the end
(T2): the recorder's work at the outputs is counted, start-up and set-up are not. Prints the
steps and node updates, which must agree between two trees being compared.
"""

from __future__ import annotations

import ctypes
import sys

from tetherdyn.config import load_scenario
from tetherdyn.simulate import simulate


def main() -> None:
    lib_path, name, scheme, dt, t1, t2, *extra = sys.argv[1:]
    lib = None if lib_path == "-" else ctypes.CDLL(lib_path)
    start = float(t1)
    overrides = [
        f'numerics.scheme="{scheme}"',
        f"numerics.dt={dt}",
        f"run.duration={float(t2)}",
        *extra,
    ]
    scenario = load_scenario(name, overrides)
    state = {"on": False}

    def progress(t: float, total: float) -> None:
        if not state["on"] and t >= start - 1e-9:
            state["on"] = True
            if lib is not None:
                lib.cg_start()

    result = simulate(scenario, progress=progress)
    if lib is not None:
        lib.cg_stop()
    print(result.attrs["steps"], result.attrs["node_updates"])


if __name__ == "__main__":
    main()

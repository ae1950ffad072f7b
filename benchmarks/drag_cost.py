"""The cost of atmospheric drag: the probe scenario against the same run without drag.

    python benchmarks/drag_cost.py [--pairs 7] [--hours 2] [--scheme explicit|imex|both]
                                   [--set KEY=VALUE ...]

Paired runs in one process (kernels compiled and warm first), alternating between the
probe scenario (the paper's deployment downward, NRLMSIS drag) and the same scenario with
``environment.atmosphere = "none"`` (the unperturbed downward deployment, which is the
paper's deployment mirrored: its series equal those of ``deploy``).  Reports per scheme
the median wall time of each, the median of the pair ratios, and the time spent building
the NRLMSIS table (``Problem.from_scenario`` with and without drag), as one JSON line per
scheme, with the scheme's multirate interval of the drag (``slow_force_steps``; ``--set
numerics.slow_force_steps=1`` for the drag kicked at every step, and for the IMEX scheme
``--set numerics.implicit_forces=true`` for the drag taken implicitly at every step, with
its Jacobian: ``slow_force_steps`` 0).  ``--set`` overrides go to both runs of a pair.  On a shared machine the pair ratio is the robust number (both
runs of a pair see about the same load).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from tetherdyn.config import load_scenario
from tetherdyn.simulate import Problem, simulate


def _scenario(atmosphere: str, scheme: str, hours: float, extra: list[str]):
    return load_scenario(
        "probe",
        [
            f'environment.atmosphere="{atmosphere}"',
            f'numerics.scheme="{scheme}"',
            f"run.duration={hours * 3600.0}",
            *extra,
        ],
    )


def _timed(sc) -> float:
    t0 = time.perf_counter()
    r = simulate(sc)
    assert r.status == "completed", r.message
    return time.perf_counter() - t0


def measure(scheme: str, pairs: int, hours: float, extra: list[str]) -> dict[str, object]:
    drag = _scenario("nrlmsis", scheme, hours, extra)
    plain = _scenario("none", scheme, hours, extra)
    _timed(drag), _timed(plain)  # compile / warm up
    t_drag, t_plain, ratios = [], [], []
    for k in range(pairs):
        order = (drag, plain) if k % 2 == 0 else (plain, drag)
        times = {id(sc): _timed(sc) for sc in order}
        t_drag.append(times[id(drag)])
        t_plain.append(times[id(plain)])
        ratios.append(t_drag[-1] / t_plain[-1])
    t0 = time.perf_counter()
    Problem.from_scenario(drag)
    setup_drag = time.perf_counter() - t0
    t0 = time.perf_counter()
    Problem.from_scenario(plain)
    setup_plain = time.perf_counter() - t0
    return {
        "scheme": scheme,
        "hours": hours,
        "dt_s": drag.dt,
        "slow_force_steps": drag.slow_force_steps,
        "pairs": pairs,
        "median_drag_s": statistics.median(t_drag),
        "median_plain_s": statistics.median(t_plain),
        "median_pair_ratio": statistics.median(ratios),
        "setup_drag_s": setup_drag,
        "setup_plain_s": setup_plain,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=7)
    ap.add_argument("--hours", type=float, default=2.0)
    ap.add_argument("--scheme", choices=["explicit", "imex", "both"], default="both")
    ap.add_argument("--set", action="append", default=[], help="a scenario override")
    args = ap.parse_args()
    schemes = ["explicit", "imex"] if args.scheme == "both" else [args.scheme]
    for scheme in schemes:
        print(json.dumps(measure(scheme, args.pairs, args.hours, args.set)), flush=True)


if __name__ == "__main__":
    main()

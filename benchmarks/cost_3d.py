"""The cost of a 3-D run: the same scenario planar and with out-of-plane motion.

    python benchmarks/cost_3d.py [--pairs 7] [--hours 1] [--scheme explicit|imex|both]
                                 [--scenario stationkeep] [--set KEY=VALUE ...]

Paired runs in one process (kernels compiled and warm first), alternating between the
scenario as given (planar: it runs through the planar specialization) and the same scenario
with ``initial.out_of_plane_deg = 2`` and ``initial.w_amplitude = 1`` (the 3-D kernels).
Default: stationkeeping at 100 km. Reports per scheme the median wall time of each, the
median of the pair ratios and the node updates (equal in both runs), one JSON line per
scheme. On a shared machine the pair ratio is the robust number.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from tetherdyn.config import load_scenario
from tetherdyn.simulate import simulate

OUT_OF_PLANE = ["initial.out_of_plane_deg=2", "initial.w_amplitude=1"]


def _scenario(name: str, scheme: str, hours: float, extra: list[str]):
    return load_scenario(
        name, [f'numerics.scheme="{scheme}"', f"run.duration={hours * 3600.0}", *extra]
    )


def _timed(sc) -> tuple[float, int]:
    t0 = time.perf_counter()
    r = simulate(sc)
    assert r.status == "completed", r.message
    return time.perf_counter() - t0, int(r.attrs["node_updates"])


def measure(
    name: str, scheme: str, pairs: int, hours: float, extra: list[str]
) -> dict[str, object]:
    planar = _scenario(name, scheme, hours, extra)
    spatial = _scenario(name, scheme, hours, [*extra, *OUT_OF_PLANE])
    _timed(planar), _timed(spatial)  # compile / warm up
    t_planar, t_3d, ratios = [], [], []
    updates = (0, 0)
    for k in range(pairs):
        order = (planar, spatial) if k % 2 == 0 else (spatial, planar)
        times = {id(sc): _timed(sc) for sc in order}
        t_planar.append(times[id(planar)][0])
        t_3d.append(times[id(spatial)][0])
        updates = (times[id(planar)][1], times[id(spatial)][1])
        ratios.append(t_3d[-1] / t_planar[-1])
    return {
        "scenario": name,
        "scheme": scheme,
        "hours": hours,
        "dt_s": planar.dt,
        "pairs": pairs,
        "node_updates_planar": updates[0],
        "node_updates_3d": updates[1],
        "median_planar_s": statistics.median(t_planar),
        "median_3d_s": statistics.median(t_3d),
        "median_pair_ratio": statistics.median(ratios),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=7)
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--scheme", choices=["explicit", "imex", "both"], default="both")
    ap.add_argument("--scenario", default="stationkeep")
    ap.add_argument("--set", action="append", default=["initial.length=100km"])
    args = ap.parse_args()
    schemes = ["explicit", "imex"] if args.scheme == "both" else [args.scheme]
    for scheme in schemes:
        print(
            json.dumps(measure(args.scenario, scheme, args.pairs, args.hours, args.set)),
            flush=True,
        )


if __name__ == "__main__":
    main()

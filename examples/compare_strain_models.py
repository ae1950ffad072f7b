"""Compare the two strain models on the paper's retrieval (Sec. V, Fig. 5g).

Eq. (1), the large-deflection strain eps = u_s + (1/2) v_s^2, against
the linear strain eps = u_s.  The paper: "if eps is assumed to be equal to du/ds, results
of Figs. 5 can not be obtained because the tether will be incorrectly assumed to be slack".

Runs the ``retrieve`` scenario once with each model and prints, per model: slack (strain
<= 0 anywhere, any output), the smallest strain, peak |v| at 5 km, peak |u - u_e| and the
Eq. (16) residual; and, for the large-deflection run, in how many u snapshots du/ds < 0
somewhere on the tether: there the linear strain, read on the same solution, would say
"slack" while the large-deflection strain (the tension) stays positive.

    python examples/compare_strain_models.py                   # dx = 250 m, 20 h
    python examples/compare_strain_models.py --dx 1000 --hours 10
"""

from __future__ import annotations

import argparse

import numpy as np

from tetherdyn.config import load_scenario
from tetherdyn.simulate import Result, simulate

PAPER_COURANT = 0.9973698745534


def negative_du_ds_snapshots(r: Result) -> tuple[int, int, float]:
    """(snapshots with du/ds < 0 on some deployed segment, snapshots, smallest du/ds)."""
    u = r.snapshot_u
    dus = (u[:, :-1] - u[:, 1:]) / r.scenario.numerics.dx  # s grows towards the subsatellite
    with np.errstate(invalid="ignore"):
        negative = np.nanmin(dus, axis=1) < 0
    return int(negative.sum()), u.shape[0], float(np.nanmin(dus))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dx", type=float, default=250.0, help="node spacing, m")
    parser.add_argument("--hours", type=float, default=20.0, help="simulated time, h")
    args = parser.parse_args()

    runs = {}
    print(
        f"{'strain model':18s} {'status':10s} {'slack':5s} {'min strain':>10s} "
        f"{'peak |v| 5 km':>13s} {'peak |u-u_e|':>12s} {'Eq. 16 resid.':>13s}"
    )
    for model in ("large_deflection", "linear"):
        sc = load_scenario(
            "retrieve",
            {
                "numerics.strain": model,
                "numerics.dx": args.dx,
                "numerics.courant": PAPER_COURANT,
                "run.duration": args.hours * 3600,
                "output.snapshot_interval": 300.0,
            },
        )
        r = simulate(sc)
        s = r.summary()
        runs[model] = r
        print(
            f"{model:18s} {r.status:10s} {'yes' if s['slack'] else 'no':5s} "
            f"{r.series['strain_min'].min():10.2e} {s['peak_abs_v_probe_m']:11.1f} m "
            f"{s['peak_abs_u_subsatellite_m']:10.2f} m {100 * s['eq16_max_relative_error']:11.3f} %"
        )
    count, total, smallest = negative_du_ds_snapshots(runs["large_deflection"])
    print(
        f"large deflection: du/ds < 0 somewhere in {count} of {total} snapshots "
        f"(smallest {smallest:.2e}), while the strain stays >= "
        f"{runs['large_deflection'].series['strain_min'].min():.2e}"
    )
    for model, r in runs.items():
        print(f"slack_outputs_{model} = {int(r.series['slack'].sum())}")
    print(f"negative_du_ds_snapshots_large_deflection = {count}")


if __name__ == "__main__":
    main()

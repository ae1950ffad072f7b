"""Reproduce one figure of the paper: Fig. 4a, the deployed length during deployment.

Runs the built-in ``deploy`` scenario (Eq. 20: 10 km at 10 m/s, mission-function law to
100 km, 20 h), saves the results file, and draws Fig. 4a from that file.

    python examples/reproduce_fig4a.py                 # the paper's grid, dx = 250 m (~10 s)
    python examples/reproduce_fig4a.py --dx 1000       # coarse grid, same Courant number (~2 s)

Prints the time from which the length stays within 0.2 % of 100 km (the paper: "after
approximately 15 h").
"""

from __future__ import annotations

import argparse
from pathlib import Path

from tetherdyn.config import load_scenario
from tetherdyn.plotting import plot_paper_panel
from tetherdyn.results import open_results, save
from tetherdyn.simulate import simulate

PAPER_COURANT = 0.9973698745534  # dt = 0.0365 s at dx = 250 m


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dx", type=float, default=250.0, help="node spacing, m")
    parser.add_argument("--out", type=Path, default=Path("out/examples"), help="output folder")
    args = parser.parse_args()

    overrides = [f"numerics.dx={args.dx}", f"numerics.courant={PAPER_COURANT}"]
    result = simulate(load_scenario("deploy", overrides))
    nc = save(result, args.out / "deploy.nc")
    png = plot_paper_panel(open_results(nc), 4, "a", args.out / "fig4a.png")
    hours = result.summary()["settle_time_0.2pct_s"] / 3600
    print(f"figure: {png}")
    print(f"settle_time_0.2pct_h = {hours:.3f}  (paper: about 15 h)")


if __name__ == "__main__":
    main()

"""Gain study: deployment time against the mission-function weight a2.

Runs the ``deploy`` scenario (10 km -> 100 km) for several a2 and reports the time from
which the length stays within 0.2 % of the target, the peak libration and the steady
torque; draws settle time against a2.  The paper's a2 = 0.002 gives about 15 h.

    python examples/gain_study_a2.py                              # dx = 1000 m (coarse)
    python examples/gain_study_a2.py --a2 0.001 0.002 0.004 0.008 --dx 500
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from tetherdyn.config import load_scenario
from tetherdyn.simulate import simulate

PAPER_COURANT = 0.9973698745534


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--a2", type=float, nargs="+", default=[0.001, 0.002, 0.004])
    parser.add_argument("--dx", type=float, default=1000.0, help="node spacing, m")
    parser.add_argument("--hours", type=float, default=20.0, help="simulated time, h")
    parser.add_argument("--out", type=Path, default=Path("out/examples"), help="output folder")
    args = parser.parse_args()

    rows = []
    print(
        f"{'a2':>8s} {'settle 0.2 % [h]':>17s} {'peak |Theta| [deg]':>19s} {'steady torque [N m]':>20s}"
    )
    for a2 in args.a2:
        sc = load_scenario(
            "deploy",
            [
                f"control.a2={a2}",
                f"numerics.dx={args.dx}",
                f"numerics.courant={PAPER_COURANT}",
                f"run.duration={args.hours * 3600}",
            ],
        )
        s = simulate(sc).summary()
        hours = s["settle_time_0.2pct_s"] / 3600
        rows.append((a2, hours))
        print(
            f"{a2:8.4g} {hours:17.2f} {abs(s['peak_libration_deg']):19.2f} {s['torque_steady_Nm']:20.1f}"
        )
        print(f"settle_time_0.2pct_h[a2={a2:g}] = {hours:.3f}")

    fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    ax.plot([a for a, _ in rows], [h for _, h in rows], "o-")
    ax.set_xscale("log")
    ax.set_xlabel("mission-function weight $a_2$")
    ax.set_ylabel("deployment time (within 0.2 % of 100 km) [h]")
    ax.set_title(f"Deployment time against a2 (dx = {args.dx:g} m)", fontsize=10)
    ax.grid(alpha=0.3)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "gain_study_a2.png"
    fig.savefig(path, dpi=120)
    print(f"figure: {path}")


if __name__ == "__main__":
    main()

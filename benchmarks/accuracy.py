"""IMEX accuracy against dt on the paper's scenarios (a table for docs/performance.md).

Each headline number of the deployment and the retrieval with the IMEX scheme at several
steps, as the difference from the explicit scheme at the paper's step on the same grid.
Writes benchmarks/accuracy.md.
"""

from __future__ import annotations

import sys
from pathlib import Path

from tetherdyn.config import load_scenario
from tetherdyn.simulate import simulate

HEADLINE = [
    ("settle_time_0.2pct_s", "settle 0.2 %", "rel", 0.02, 1 / 3600, "h"),
    ("peak_libration_deg", "peak libration", "abs", 0.2, 1.0, "deg"),
    ("peak_abs_u_subsatellite_m", "peak abs(u-u_e)", "abs", 0.05, 1.0, "m"),
    ("late_abs_u_subsatellite_m", "late abs(u-u_e)", "abs", 0.05, 1.0, "m"),
    ("peak_abs_v_probe_m", "peak abs(v) 5 km", "rel", 0.02, 1.0, "m"),
    ("late_abs_v_probe_m", "late abs(v) 5 km", "rel", 0.02, 1.0, "m"),
    ("torque_steady_Nm", "steady torque", "abs", 0.5, 1.0, "N m"),
    ("torque_min_60s_mean_Nm", "min 60-s torque", "abs", 0.5, 1.0, "N m"),
]
STEPS = [0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.9]


def main() -> None:
    steps = [float(x) for x in sys.argv[1:]] or STEPS
    lines = []
    for name in ("deploy", "retrieve"):
        ref_run = simulate(load_scenario(name))
        ref = ref_run.summary()
        head = (
            "| " + name + " | explicit 0.0365 s | " + " | ".join(f"imex {dt:g} s" for dt in steps)
        )
        lines += [head + " |", "|---|---:|" + "---:|" * len(steps)]
        runs = {}
        for dt in steps:
            sc = load_scenario(name, ['numerics.scheme="imex"', f"numerics.dt={dt}"])
            r = simulate(sc)
            runs[dt] = (r.summary(), r.attrs["wall_time_s"], sc.transverse_courant, r.status)
        lines.append("| c_t dt/dx | - | " + " | ".join(f"{runs[dt][2]:.2f}" for dt in steps) + " |")
        lines.append(
            f"| wall (s) | {ref_run.attrs['wall_time_s']:.2f} | "
            + " | ".join(f"{runs[dt][1]:.2f}" for dt in steps)
            + " |"
        )
        for key, label, kind, tol, scale, unit in HEADLINE:
            cells = []
            for dt in steps:
                s = runs[dt][0]
                if runs[dt][3] != "completed":
                    cells.append(runs[dt][3])
                    continue
                d = s[key] - ref[key]
                bound = max(tol if kind == "abs" else 0.0, 0.02 * abs(ref[key]))
                mark = "" if abs(d) <= bound else " !"
                cells.append(f"{d * scale:+.3g}{mark}")
            lines.append(
                f"| {label} ({unit}) | {ref[key] * scale:.4g} | " + " | ".join(cells) + " |"
            )
        lines.append("")
    text = "\n".join(lines)
    print(text)
    (Path(__file__).resolve().parent / "accuracy.md").write_text(text + "\n")


if __name__ == "__main__":
    main()

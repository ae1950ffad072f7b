"""tetherdyn benchmark suite (``make bench``): median of repeated runs, each in a fresh process.

Cases: the paper's deployment and retrieval (20 h) and stationkeeping at 100 km (6 h),
with the explicit scheme at the paper's step and the IMEX scheme at larger steps.
Prints a Markdown table (wall time, simulated-to-wall ratio, steps/s, node updates/s,
time to first output, peak RSS, results-file size) and writes it with the machine
description to ``benchmarks/results.md`` and ``benchmarks/results.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

CASES = [
    ("deploy", "explicit", 0.0365, []),
    ("deploy", "imex", 0.5, []),
    ("deploy", "imex", 1.0, []),
    ("retrieve", "explicit", 0.0365, []),
    ("retrieve", "imex", 0.5, []),
    ("retrieve", "imex", 1.0, []),
    ("stationkeep", "explicit", 0.0365, ["initial.length=100km", "run.duration=6h"]),
    ("stationkeep", "imex", 0.5, ["initial.length=100km", "run.duration=6h"]),
]


def machine() -> dict[str, str]:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba
    import numpy

    import tetherdyn

    cores = str(len(__import__("os").sched_getaffinity(0)))
    return {
        "cpu": cpu,
        "cores": cores,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "tetherdyn": tetherdyn.__version__,
    }


def run_case(name: str, scheme: str, dt: float, extra: list[str], src: str | None = None) -> dict:
    """One case in a fresh process; ``src``: another checkout's ``src`` to run instead."""
    cmd = [sys.executable, str(HERE / "case.py"), name, scheme, str(dt), *extra]
    env = {**os.environ, "PYTHONPATH": src} if src else None
    # pin to one core, as the targets are stated for one core
    try:
        cmd = ["taskset", "-c", "0", *cmd]
        out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
    except (FileNotFoundError, subprocess.CalledProcessError):
        cmd = cmd[3:]
        out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3, help="runs per case (median reported)")
    ap.add_argument("--only", default="", help="run only cases whose scenario contains this")
    ap.add_argument(
        "--before",
        default="",
        help="another checkout's src: run each case from it and from this tree in turns, "
        "and report both medians and their ratio (same rounds, same load)",
    )
    args = ap.parse_args()
    if args.before:
        compare(args.before, args.repeat, args.only)
        return
    # warm the numba cache once so every measured run is a cached start
    run_case("stationkeep", "explicit", 0.0365, ["run.duration=60"])
    run_case("stationkeep", "imex", 0.5, ["run.duration=60"])
    rows = []
    for name, scheme, dt, extra in CASES:
        if args.only and args.only not in name:
            continue
        runs = [run_case(name, scheme, dt, extra) for _ in range(args.repeat)]
        med = {
            k: statistics.median(r[k] for r in runs)
            for k in ("wall_s", "first_output_s", "peak_rss_mb")
        }
        r0 = runs[0]
        rows.append(
            {
                **r0,
                **med,
                "repeat": args.repeat,
                "walls": [r["wall_s"] for r in runs],
                "ratio": r0["simulated_s"] / med["wall_s"],
                "steps_per_s": r0["steps"] / med["wall_s"],
                "node_updates_per_s": r0["node_updates"] / med["wall_s"],
            }
        )
        print(f"done: {name} {scheme} dt={dt}: median {med['wall_s']:.2f} s", file=sys.stderr)
    by = {(r["scenario"], r["scheme"], r["dt_s"]): r for r in rows}
    lines = [
        "| case | scheme | dt (s) | wall (s, median) | sim/wall | steps/s | node updates/s | first output (s) | peak RSS (MB) | file (MB) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['scenario']} ({r['simulated_s'] / 3600:g} h) | {r['scheme']} | {r['dt_s']:g} | {r['wall_s']:.2f} | "
            f"{r['ratio']:,.0f} | {r['steps_per_s']:,.0f} | {r['node_updates_per_s']:.3g} | "
            f"{r['first_output_s']:.2f} | {r['peak_rss_mb']:.0f} | {r['file_mb']:.1f} |"
        )
    ratios = []
    for (name, scheme, dt), r in by.items():
        if scheme == "imex" and (name, "explicit", 0.0365) in by:
            e = by[(name, "explicit", 0.0365)]
            ratios.append(
                f"- {name}: IMEX (dt = {dt:g} s) / explicit wall = {r['wall_s'] / e['wall_s']:.3f}"
            )
    info = machine()
    text = "\n".join(
        [
            f"Machine: {info['cpu']}, {info['cores']} cores available, runs pinned to one core; "
            f"Python {info['python']}, numpy {info['numpy']}, numba {info['numba']}, tetherdyn {info['tetherdyn']}.",
            f"Median of {args.repeat} runs per case, each in a fresh process with a warm numba cache.",
            "",
            *lines,
            "",
            *ratios,
            "",
        ]
    )
    print(text)
    (HERE / "results.md").write_text(text)
    (HERE / "results.json").write_text(json.dumps({"machine": info, "rows": rows}, indent=1))


def compare(before: str, repeat: int, only: str) -> None:
    """Before/after medians, measured in the same rounds (before, after, before, ...)."""
    for src in (before, None):
        run_case("stationkeep", "explicit", 0.0365, ["run.duration=60"], src)
        run_case("stationkeep", "imex", 0.5, ["run.duration=60"], src)
    lines = [
        f"Before: {before}; after: this tree. Median of {repeat} runs each, taken in turns, "
        "each in a fresh process pinned to one core, warm numba cache.",
        "",
        "| case | scheme | dt (s) | before (s) | after (s) | after / before |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for name, scheme, dt, extra in CASES:
        if only and only not in name:
            continue
        walls: dict[str, list[float]] = {"before": [], "after": []}
        for _ in range(repeat):
            walls["before"].append(run_case(name, scheme, dt, extra, before)["wall_s"])
            walls["after"].append(run_case(name, scheme, dt, extra)["wall_s"])
        b, a = (statistics.median(walls[k]) for k in ("before", "after"))
        lines.append(f"| {name} | {scheme} | {dt:g} | {b:.3f} | {a:.3f} | {a / b:.3f} |")
        print(lines[-1], file=sys.stderr)
    text = "\n".join(lines) + "\n"
    print(text)
    (HERE / "comparison.md").write_text(text)


if __name__ == "__main__":
    main()

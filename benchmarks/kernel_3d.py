"""The IMEX kernels alone, planar against 3-D: ns per node and step (and per part).

    python benchmarks/kernel_3d.py [--rounds 3] [--repeats 7] [--steps 200] [--set KEY=VALUE ...]

Stationkeeping at 100 km (dx = 250 m, 400 nodes) by default, warmed up for 60 simulated
seconds, planar and with ``initial.out_of_plane_deg = 2``, ``initial.w_amplitude = 1``. Per
round and dimension (the dimensions alternating in one process): the fastest of ``repeats``
calls of ``advance_imex_nd`` of ``steps`` steps each, and the factorization
(``block_factorize``) and one substitution (``block_solve``) alone on the same state, each
the fastest of ``repeats`` compiled loops of ``steps`` calls. Prints one JSON line per round
and dimension (ns per node: per step, per factorization, per substitution) and, last, the
medians over the rounds and the 3-D / planar ratios.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
from numba import njit

from tetherdyn.config import load_scenario
from tetherdyn.numerics import imex
from tetherdyn.numerics.schemes import Workspace
from tetherdyn.physics import environment, tether
from tetherdyn.physics.vector import ZERO2, ZERO3
from tetherdyn.simulate import Problem

OUT_OF_PLANE = ["initial.out_of_plane_deg=2", "initial.w_amplitude=1"]


@njit(cache=False)
def _factorize_loop(calls, m, q4, lb, kc, jac, plast, proto, proto_mat, work):
    for _ in range(calls):
        imex.block_factorize(
            m, q4, lb, kc, jac[1], jac[2], jac[3], jac[4], jac[5], plast, proto, proto_mat, work
        )


@njit(cache=False)
def _solve_loop(calls, m, q4, jac, rhs, bp, dr, fh, border, proto):
    s = 0.0
    for _ in range(calls):
        s += imex.block_solve(
            m, q4, jac[1], jac[2], jac[3], jac[4], jac[5], rhs, bp, dr, fh, border, proto
        )
    return s


class Case:
    """A warmed-up stationkeeping state of one dimension and its kernel inputs."""

    def __init__(self, extra: list[str], warm_s: float) -> None:
        sc = load_scenario("stationkeep", ['numerics.scheme="imex"', *extra])
        self.pb = pb = Problem.from_scenario(sc)
        self.state = pb.state.copy()
        self.work = Workspace.for_state(self.state)
        n_warm = round(pb.scaling.to_dimensionless(warm_s, "time") / pb.dt)
        if n_warm > 0:
            self._advance(n_warm)
        self.ndim = self.state.pos.shape[1]
        self.proto = ZERO2 if self.ndim == 2 else ZERO3

    def _advance(self, n: int) -> None:
        pb = self.pb
        ok = pb.scheme.advance(
            self.state, pb.prm, pb.ctrl, pb.dt, n, self.work, pb.forces, pb.orbit
        )
        assert ok

    @property
    def nodes(self) -> int:
        return int(self.state.m) + 1

    def step_ns(self, steps: int, repeats: int) -> float:
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            self._advance(steps)
            best = min(best, time.perf_counter() - t0)
        return best / (steps * self.nodes) * 1e9

    def _inputs(self):
        pb, st = self.pb, self.state
        prm = pb.parameters
        m, dx, dt = st.m, prm.dx, pb.dt
        h = st.length - m * dx
        q4, half = 0.25 * dt * dt, 0.5 * dt
        env = environment.at(0.0, prm)
        masses = np.array(
            [tether.node_mass(j, m, h, dx, prm.subsatellite_mass) for j in range(m + 1)]
        )
        n = m + 2
        nn = self.ndim * self.ndim
        kc, lb = np.zeros((n, nn)), np.zeros((n, nn))
        imex._tangents(
            self.proto,
            st.pos,
            st.vel,
            m,
            h,
            dx,
            self.work.eps,
            prm.strain_model,
            prm.compression,
            masses,
            env,
            q4,
            half,
            kc,
            lb,
        )
        return m, q4, lb, kc

    def parts_ns(self, calls: int, repeats: int) -> tuple[float, float]:
        m, q4, lb, kc = self._inputs()
        nd = self.ndim
        nn = nd * nd
        jac = np.zeros((6, m + 2, nn))
        plast = np.zeros(nn)
        pmat = (0.0,) * nn
        work = np.empty((nd, 2 * nd))
        rng = np.random.default_rng(1)
        rhs = rng.normal(size=(m + 2, nd))
        bp, dr = np.zeros((m + 2, nd)), np.zeros((m + 2, nd))
        fh = tuple(0.01 * rng.normal(size=nd))
        border = (True, tuple(0.01 * rng.normal(size=nd)), 1.5, 0.1, 0.2)
        best_f = best_s = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            _factorize_loop(calls, m, q4, lb, kc, jac, plast, self.proto, pmat, work)
            best_f = min(best_f, time.perf_counter() - t0)
            t0 = time.perf_counter()
            _solve_loop(calls, m, q4, jac, rhs, bp, dr, fh, border, self.proto)
            best_s = min(best_s, time.perf_counter() - t0)
        scale = 1e9 / (calls * self.nodes)
        return best_f * scale, best_s * scale


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--warm", type=float, default=60.0, help="simulated seconds before timing")
    ap.add_argument("--set", action="append", default=["initial.length=100km"])
    args = ap.parse_args()
    cases = {2: Case(args.set, args.warm), 3: Case([*args.set, *OUT_OF_PLANE], args.warm)}
    for c in cases.values():  # compile the loops
        c.parts_ns(1, 1)
    rows: dict[int, list[tuple[float, float, float]]] = {2: [], 3: []}
    for k in range(args.rounds):
        for nd in (2, 3) if k % 2 == 0 else (3, 2):
            c = cases[nd]
            step = c.step_ns(args.steps, args.repeats)
            fact, solve = c.parts_ns(args.steps, args.repeats)
            rows[nd].append((step, fact, solve))
            print(
                json.dumps(
                    {
                        "round": k,
                        "ndim": nd,
                        "nodes": c.nodes,
                        "step_ns": round(step, 2),
                        "factorize_ns": round(fact, 2),
                        "solve_ns": round(solve, 2),
                    }
                ),
                flush=True,
            )
    med = {nd: [statistics.median(r[i] for r in rows[nd]) for i in range(3)] for nd in rows}
    print(
        json.dumps(
            {
                "median_planar_ns": [round(x, 2) for x in med[2]],
                "median_3d_ns": [round(x, 2) for x in med[3]],
                "ratio_3d_planar": [round(a / b, 3) for a, b in zip(med[3], med[2], strict=True)],
                "columns": ["step", "factorize", "solve"],
            }
        ),
        flush=True,
    )


if __name__ == "__main__":
    main()

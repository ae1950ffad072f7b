"""The diagnostics recorded at an output time, compiled (one call per output).

:func:`record_output` evaluates what :class:`tetherdyn.simulate._Recorder` stores for one
output: the scalar diagnostics of the state, the displacements u, v, the discrete
equilibrium's H_hat_e at the current l (cached on (m, l)), end tensions, the probe, the
torque mean, and the maxima the physical-bounds check needs, writing column ``k`` of the
series table in the paper's dimensionless variables.  The rows are :data:`SERIES`, the one
definition of every recorded series (name, unit, long name, and the scaling quantity by
which the driver converts the row to SI, once, when it builds the result).  The Python
recorder only adds what depends on Python objects (the control
law's mission function, snapshots, the first slack).  The arithmetic is the one the
Python recorder did with numpy, operation for operation, so the recorded floats are the
same.

3-D runs record three more series (:attr:`SeriesDefinition.three_d`: the out-of-plane
angle phi, its rate and w at the probe; docs/model_3d.md) through the 3-D specialization
:func:`record_output_3d`; a planar run's results carry only the planar series.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..physics import force_terms
from ..physics import tether as T
from ..physics.equilibrium import _discrete_equilibrium
from ..physics.layout import slots, unpack
from ..physics.strain import tension
from ..physics.vector import NDIM, ZERO2, ZERO3
from .mesh import (
    INTEGERS,
    SCALARS,
)


@dataclass(frozen=True)
class SeriesDefinition:
    """One recorded time series: its name, how its dimensionless value becomes SI, its
    SI unit and its long name (the results file's ``units`` and ``long_name``).

    ``quantity`` names the :meth:`tetherdyn.parameters.Scaling.unit` that converts the
    recorded (dimensionless) value to ``unit``; ``None`` for values that are the same in
    both systems (angles, strains, counts, and the quantities that are dimensionless by
    definition, such as the mission function).
    """

    name: str
    quantity: str | None
    unit: str
    long_name: str
    #: recorded by 3-D runs only (out-of-plane motion); a planar run's results omit it
    three_d: bool = False


#: Every series of the series table, in row order (row 0 of the table is the time).
#: The single definition: the row constants below, the results file's variables, their
#: units and long names, and the conversion to SI are all read from it.
SERIES: tuple[SeriesDefinition, ...] = (
    SeriesDefinition("length", "length", "m", "deployed unstretched tether length l"),
    SeriesDefinition("length_rate", "velocity", "m/s", "reel-out rate l'"),
    SeriesDefinition("libration", None, "rad", "libration angle Theta"),
    SeriesDefinition("libration_rate", "rate", "rad/s", "libration rate Theta'"),
    SeriesDefinition(
        "libration_out_of_plane",
        None,
        "rad",
        "out-of-plane libration angle phi (elevation of the chord above the orbit plane)",
        three_d=True,
    ),
    SeriesDefinition(
        "libration_out_of_plane_rate", "rate", "rad/s", "out-of-plane libration rate phi'", True
    ),
    SeriesDefinition("hamiltonian", "energy", "J", "Hamiltonian H, Eq. (8)"),
    SeriesDefinition("modified_hamiltonian", "energy", "J", "modified Hamiltonian H_hat, Eq. (9)"),
    SeriesDefinition(
        "equilibrium_hamiltonian",
        "energy",
        "J",
        "H_hat_e(l), Eq. (11), of the discrete equilibrium on the mesh",
    ),
    SeriesDefinition("elastic_u_subsatellite", "length", "m", "u - u_e at the subsatellite"),
    SeriesDefinition("u_subsatellite", "length", "m", "u at the subsatellite"),
    SeriesDefinition(
        "tension_reelout",
        "force",
        "N",
        "tension at the reel-out point (extrapolated from the segment tensions)",
    ),
    SeriesDefinition(
        "tension_subsatellite",
        "force",
        "N",
        "tension at the subsatellite (extrapolated from the segment tensions)",
    ),
    SeriesDefinition("v_probe", "length", "m", "transverse displacement v at the probe"),
    SeriesDefinition(
        "w_probe", "length", "m", "out-of-plane transverse displacement w at the probe", True
    ),
    SeriesDefinition("strain_ratio_probe", None, "1", "(1/2)(dv/ds)^2 / strain at the probe"),
    SeriesDefinition("strain_min", None, "1", "smallest strain on the deployed tether"),
    SeriesDefinition("strain_max", None, "1", "largest strain on the deployed tether"),
    SeriesDefinition("slack", None, "1", "strain <= 0 somewhere on the deployed tether"),
    SeriesDefinition("torque", "torque", "N m", "drum torque Tr"),
    SeriesDefinition(
        "torque_mean", "torque", "N m", "drum torque averaged over the preceding output interval"
    ),
    SeriesDefinition(
        "mission_function",
        None,
        "1",
        "mission function M, Eq. (10), dimensionless (the paper's scaling: "
        "weights a1, a2, a3 on dimensionless l', l and H_hat - H_hat_e)",
    ),
    SeriesDefinition(
        "mission_dissipation",
        None,
        "1",
        "integral of k l'^2 dt, the decrease of M by Eq. (16), dimensionless as M",
    ),
    SeriesDefinition(
        "reel_work",
        "energy",
        "J",
        "integral of T_reel l' dt: work done by the deployed tether on the reel",
    ),
    SeriesDefinition(
        "energy_inflow",
        "energy",
        "J",
        "integral of l'(l'^2/2 - 3/2 Omega^2 (d cos alpha)^2) dt: energy carried in at O",
    ),
    SeriesDefinition(
        "deployed_nodes", None, "1", "number of deployed mesh nodes (subsatellite included)"
    ),
    SeriesDefinition(
        "force_work",
        "energy",
        "J",
        "work done by the non-conservative force terms ([[forces]]; 0 without any)",
    ),
    SeriesDefinition(
        "frame_work",
        "energy",
        "J",
        "work done by the time dependence of an eccentric or J2 orbit's frame (Euler force, "
        "varying gravity gradient and frame rate; 0 on a circular orbit)",
    ),
    SeriesDefinition(
        "true_anomaly",
        None,
        "rad",
        "true anomaly nu of the reference orbit, unwrapped (circular orbit: the argument of "
        "latitude from orbit.true_anomaly_deg advanced at the orbit rate; J2: nu(0) plus the "
        "frame's turn about the orbit normal)",
    ),
    SeriesDefinition(
        "motor_power",
        "power",
        "W",
        "mechanical motor power -Tr l'/r_D at the output time (> 0: the motor does work)",
    ),
    SeriesDefinition(
        "motor_energy",
        "energy",
        "J",
        "electrical energy drawn by the motor: integral of P/eta driving, P eta_regen braking",
    ),
)

#: Row names of the series table: row 0 the output time (dimensionless), then :data:`SERIES`.
ROWS: tuple[str, ...] = ("time", *(d.name for d in SERIES))
#: Scaling quantity of each row (``None``: the same in SI), for the one conversion to SI.
ROW_QUANTITIES: tuple[str | None, ...] = ("time", *(d.quantity for d in SERIES))

# Row indices (compile-time constants of the kernel), derived from ROWS.
#: The row of each recorded series in the kernel's output table (``table[ROW.time, k]``),
#: in the order of :data:`ROWS` (row 0 the output time, then :data:`SERIES`).
ROW = slots("Rows", time="output time", **{d.name: d.long_name for d in SERIES})

# Layout of the recorder's own state ``memo``.
MEMO = slots(
    "Memo",
    eq_m="node count of the cached equilibrium (-1: none)",
    eq_length="its l",
    eq_h="its H_hat_e",
    last_time="time of the previous output (torque mean)",
    last_torque_integral="the torque integral at the previous output (torque mean)",
    u_max="max abs(u) over the deployed nodes (dimensionless; bounds check)",
    v_max="max abs(v) over the deployed nodes (dimensionless; bounds check)",
    slope_max="max transverse slope |(v, w)_j+1 - (v, w)_j| / dx, interior segments",
)


@njit(cache=True)
def _equilibrium_hamiltonian(
    length, m, prm, memo, eq_q, eq_pos, eq_vel, eq_force, eq_eps, eq_d, time, fdata, findex
):
    """H_hat_e of the discrete equilibrium at l on m + 1 nodes (recomputed when (m, l) changes),
    with the potential of the conservative force terms at ``time`` (when it was computed)."""
    if memo[MEMO.eq_m] == m and memo[MEMO.eq_length] == length:
        return memo[MEMO.eq_h]
    _discrete_equilibrium(length, m, prm, eq_q, fdata, findex)
    for j in range(m + 1):
        eq_pos[j, 0] = eq_q[j]
        for c in range(1, NDIM):
            eq_pos[j, c] = 0.0
        for c in range(NDIM):
            eq_vel[j, c] = 0.0
    # own buffers: the work arrays hold the current state's strains
    T.diagnostics(eq_pos, eq_vel, m, length, 0.0, prm, eq_force, eq_eps, eq_d)
    if findex.shape[0] > 0:  # the conservative force terms' potential
        eq_d[T.DIAGNOSTICS.hat_h] += force_terms.potential_energy(
            time, fdata, findex, eq_pos, eq_vel, m, length, prm.dx, prm.subsatellite_mass
        )
    memo[MEMO.eq_m] = m
    memo[MEMO.eq_length] = length
    memo[MEMO.eq_h] = eq_d[T.DIAGNOSTICS.hat_h]
    return eq_d[T.DIAGNOSTICS.hat_h]


@njit(cache=True)
def record_output(
    pos,
    vel,
    scalars,
    integers,
    prm_vec,
    probe,
    force,
    eps,
    uv,
    eq_buf,
    d,
    memo,
    table,
    k,
    fdata,
    findex,
    orbit,
):
    """:func:`record_output_nd` of a planar state."""
    return record_output_nd(
        ZERO2,
        pos,
        vel,
        scalars,
        integers,
        prm_vec,
        probe,
        force,
        eps,
        uv,
        eq_buf,
        d,
        memo,
        table,
        k,
        fdata,
        findex,
        orbit,
    )


@njit(cache=True)
def record_output_3d(
    pos,
    vel,
    scalars,
    integers,
    prm_vec,
    probe,
    force,
    eps,
    uv,
    eq_buf,
    d,
    memo,
    table,
    k,
    fdata,
    findex,
    orbit,
):
    """:func:`record_output_nd` of a 3-D state (node arrays with a Z column)."""
    return record_output_nd(
        ZERO3,
        pos,
        vel,
        scalars,
        integers,
        prm_vec,
        probe,
        force,
        eps,
        uv,
        eq_buf,
        d,
        memo,
        table,
        k,
        fdata,
        findex,
        orbit,
    )


@njit(cache=True)
def record_output_nd(
    proto,
    pos,
    vel,
    scalars,
    integers,
    prm_vec,
    probe,
    force,
    eps,
    uv,
    eq_buf,
    d,
    memo,
    table,
    k,
    fdata,
    findex,
    orbit,
):
    """Fill column ``k`` of ``table`` (rows ``R_*``, dimensionless) from the state; see the
    module doc.  ``probe`` is the probe's fractional node index; ndim = ``len(proto)``.

    ``uv`` (3, n): u, v and w of every node (NaN beyond m; w = 0 in a planar run);
    ``eq_buf`` (4, n, 2): work space of the (planar) equilibrium (positions, velocities,
    forces; the last slot its q_e and strains); ``d``: the state's diagnostics (layout
    ``tether.D_*``); ``memo``: layout ``M_*``.  ``prm_vec``: the kernel parameters as the
    flat vector (``physics.layout``); ``fdata``/``findex``: the force terms
    (:class:`tetherdyn.physics.force_terms.ForceSet`), whose conservative potential H and
    H_hat include (the terms get the state's (n, ndim) node arrays; the equilibrium's
    planar ones).  The rows of the 3-D series are written by the 3-D specialization only.
    Returns ``(H_hat_e, q_e[0])``.
    """
    prm = unpack(prm_vec, orbit)
    m = integers[INTEGERS.m]
    length = scalars[SCALARS.length]
    rate = scalars[SCALARS.rate]
    dx = prm.dx
    u = uv[0]
    v = uv[1]
    w = uv[2]
    time = scalars[SCALARS.time]
    T.diagnostics_nd(proto, pos, vel, m, length, rate, prm, force, eps, d, time)
    if findex.shape[0] > 0:  # the conservative force terms' potential joins H and H_hat
        v_f = force_terms.potential_energy(
            time, fdata, findex, pos, vel, m, length, dx, prm.subsatellite_mass
        )
        d[T.DIAGNOSTICS.hat_h] += v_f
        d[T.DIAGNOSTICS.h] += v_f
    T.displacements_nd(proto, pos, m, length, dx, u, v, w)
    eq_q = eq_buf[3, :, 0]
    eq_eps = eq_buf[3, :, 1]
    h_e = _equilibrium_hamiltonian(
        length,
        m,
        prm,
        memo,
        eq_q,
        eq_buf[0],
        eq_buf[1],
        eq_buf[2],
        eq_eps,
        np.empty(len(T.DIAGNOSTICS)),
        time,
        fdata,
        findex,
    )
    table[ROW.time, k] = time
    table[ROW.length, k] = length
    table[ROW.length_rate, k] = rate
    table[ROW.libration, k] = d[T.DIAGNOSTICS.libration]
    table[ROW.libration_rate, k] = d[T.DIAGNOSTICS.libration_rate]
    if len(proto) == 3:
        table[ROW.libration_out_of_plane, k] = d[T.DIAGNOSTICS.out_of_plane]
        table[ROW.libration_out_of_plane_rate, k] = d[T.DIAGNOSTICS.out_of_plane_rate]
    table[ROW.hamiltonian, k] = d[T.DIAGNOSTICS.h]
    table[ROW.modified_hamiltonian, k] = d[T.DIAGNOSTICS.hat_h]
    table[ROW.equilibrium_hamiltonian, k] = h_e
    table[ROW.u_subsatellite, k] = u[0]
    table[ROW.elastic_u_subsatellite, k] = d[T.DIAGNOSTICS.distance] - eq_q[0]
    # End tensions.  At the subsatellite the segment tensions (at the segment midpoints)
    # are extrapolated linearly (second order).  At the reel-out point the reel-out
    # segment's own tension is used: the static tension gradient there is
    # 3 Omega^2 (d cos(alpha) + x), nearly zero, so the midpoint value is closer to the
    # point value than a linear extrapolation through the curvature would be.
    law = prm.compression
    n0 = tension(eps[0], law)
    if m >= 1:
        n1 = tension(eps[1], law)
        t_sub = n0 + 0.5 * (n0 - n1)
    else:
        t_sub = n0
    t_sub = tension(t_sub, law)  # the extrapolation must not invent compression
    t_reel = tension(eps[m], law)
    table[ROW.tension_reelout, k] = t_reel
    table[ROW.tension_subsatellite, k] = t_sub
    # probe: linear interpolation in the material coordinate
    jp = min(probe, float(m))
    j0 = min(math.floor(jp), max(m - 1, 0))
    w_p = jp - j0
    table[ROW.v_probe, k] = (1 - w_p) * v[j0] + w_p * v[min(j0 + 1, m)]
    if len(proto) == 3:
        table[ROW.w_probe, k] = (1 - w_p) * w[j0] + w_p * w[min(j0 + 1, m)]
    seg = min(j0, m)
    delta = dx if seg < m else length - m * dx
    v_next = v[seg + 1] if seg < m else 0.0
    slope = (v[seg] - v_next) / delta
    table[ROW.strain_ratio_probe, k] = 0.5 * slope * slope / eps[seg] if eps[seg] != 0 else np.nan
    table[ROW.strain_min, k] = d[T.DIAGNOSTICS.eps_min]
    table[ROW.strain_max, k] = d[T.DIAGNOSTICS.eps_max]
    table[ROW.slack, k] = 1.0 if d[T.DIAGNOSTICS.eps_min] <= 0.0 else 0.0
    table[ROW.torque, k] = scalars[SCALARS.torque]
    elapsed = time - memo[MEMO.last_time]
    integral = scalars[SCALARS.torque_integral]
    if elapsed > 0:
        mean = (integral - memo[MEMO.last_torque_integral]) / elapsed
    else:
        mean = scalars[SCALARS.torque]
    table[ROW.torque_mean, k] = mean
    memo[MEMO.last_time] = time
    memo[MEMO.last_torque_integral] = integral
    table[ROW.mission_dissipation, k] = scalars[SCALARS.dissipation]
    table[ROW.reel_work, k] = scalars[SCALARS.reel_work]
    table[ROW.energy_inflow, k] = scalars[SCALARS.inflow]
    table[ROW.deployed_nodes, k] = m + 1
    table[ROW.force_work, k] = scalars[SCALARS.force_work]
    table[ROW.frame_work, k] = scalars[SCALARS.frame_work]
    table[ROW.motor_power, k] = -scalars[SCALARS.torque] * rate / prm.drum_radius
    table[ROW.motor_energy, k] = scalars[SCALARS.motor_energy]
    # maxima for the physical-bounds check
    u_max = 0.0
    v_max = 0.0
    for j in range(m + 1):  # NaN-ignoring, as numpy's nanmax
        a = abs(u[j])
        if a > u_max:
            u_max = a
        a = abs(v[j])
        if a > v_max:
            v_max = a
        if len(proto) == 3:  # the transverse displacement's largest component
            a = abs(w[j])
            if a > v_max:
                v_max = a
    s_max = 0.0
    for j in range(m):
        a = abs(v[j + 1] - v[j]) / dx
        if len(proto) == 3:  # the transverse slope |(t, b)| (the wave speed, 3D.6)
            b = abs(w[j + 1] - w[j]) / dx
            a = math.sqrt(a * a + b * b)
        if a > s_max:
            s_max = a
    memo[MEMO.u_max] = u_max
    memo[MEMO.v_max] = v_max
    memo[MEMO.slope_max] = s_max
    return h_e, eq_q[0]

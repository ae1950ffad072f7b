"""The compiled interface of the configurable external force terms (``[[forces]]``).

Dimensionless (the paper's scaling: force unit E_T A_T, length unit L, time unit L / c).
The terms themselves (their settings, parameters and compiled functions) live in
:mod:`tetherdyn.forces`; the time steppers see them only through a :class:`ForceSet`
and call each term's compiled function through its address, as they call the control
laws (:mod:`tetherdyn.physics.reel`).  What the orbit itself puts on every node (gravity
gradient, Coriolis) stays in :mod:`tetherdyn.physics.environment`.

The one signature
-----------------
Every term is a numba function of :data:`FORCE_SIGNATURE`::

    f(t, p, pos, vel, mass, m, out, jac_r, jac_v, flags) -> float

acting on the whole node arrays at once (one indirect call per term and force pass, not
per node): ``t`` the time, ``p`` the term's parameter vector, ``pos``/``vel`` (n, ndim)
the node positions relative to O and velocities in the orbital frame (ndim = 2 in a planar
run: X, Y; 3 in a 3-D run: X, Y, Z; read it from ``pos.shape[1]``), ``mass`` (n,) the
lumped node masses, ``m`` the last deployed node (nodes 0 = subsatellite .. m move;
``numerics/mesh.py``), and ``flags`` a sum of

* :data:`F_FORCE`: add the force ``f_j(r, v, t)`` on node j into ``out[j, :]`` for
  j = 0..m;
* :data:`F_JACOBIAN`: add ``d f_j/d r_j`` and ``d f_j/d v_j`` into ``jac_r[j]``,
  ``jac_v[j]`` (ndim x ndim, row-major; the implicit scheme's block diagonal).  A term
  whose force on node j depends on other nodes' states leaves that coupling to the
  scheme's second Newton iteration only where it is soft; today's terms are local;
* :data:`F_POTENTIAL`: return the potential energy ``V(r, t)`` of a conservative term
  (the Hamiltonian H of Eq. 8 gets it: ``f = -grad V``);
* :data:`F_POWER`: return the power ``sum_j f_j . v_j`` of a non-conservative term (the
  steppers integrate it into the work ``SCALARS.force_work`` so that H(t) - H(0) = work).

It returns 0.0 for the flags it does not serve, and must not touch ``out``, ``jac_r``,
``jac_v`` unless asked.  Forces are in force units (not per unit mass).

A :class:`ForceSet` holds every configured term: ``data``, the terms' parameter vectors
one after the other (tables of data are arrays of any length there), and ``rows``, one
int64 row per term: the three function addresses, the offset and length of its
parameters in ``data``, its conservative flag and, for a non-conservative term, the
number of steps k between two of its evaluations in the explicit scheme (1: every step;
k > 1: the multirate kick of docs/model.md section 4.14, the force applied as an impulse
of k dt every k-th step; :meth:`ForceSet.with_slow_steps`).  With no term configured the steppers
receive None for both (:meth:`tetherdyn.numerics.schemes.Scheme.advance`), and numba
compiles a variant of them with every force branch removed: the paper's runs execute the
code they ran before this interface existed (bit-identical, and as fast).
"""

from __future__ import annotations

import warnings
from typing import NamedTuple

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.core.errors import NumbaExperimentalFeatureWarning
from numba.experimental.function_type import _get_jit_address, _get_wrapper_address
from numba.extending import intrinsic

from .tether import node_mass

warnings.filterwarnings(
    "ignore", message=".*First-class function type", category=NumbaExperimentalFeatureWarning
)

F_FORCE = 1
F_JACOBIAN = 2
F_POTENTIAL = 4
F_POWER = 8

# columns of ForceSet.rows
X_C_ADDR = 0
X_PY_ADDR = 1
X_JIT_ADDR = 2
X_OFFSET = 3
X_SIZE = 4
X_CONSERVATIVE = 5
X_EVERY = 6  # explicit scheme: steps between two evaluations of a non-conservative term
X_COLUMNS = 7

_ARR1 = types.float64[::1]
_ARR2 = types.float64[:, ::1]
#: (t, p, pos, vel, mass, m, out, jac_r, jac_v, flags) -> float
FORCE_SIGNATURE = types.float64(
    types.float64, _ARR1, _ARR2, _ARR2, _ARR1, types.int64, _ARR2, _ARR2, _ARR2, types.int64
)
FORCE_FUNCTION = types.FunctionType(FORCE_SIGNATURE)


class ForceSet(NamedTuple):
    """The configured force terms as the steppers take them (see the module doc)."""

    data: np.ndarray  # float64: the terms' parameter vectors, concatenated
    rows: np.ndarray  # int64 (terms, X_COLUMNS)

    @property
    def n_terms(self) -> int:
        return int(self.rows.shape[0])

    @classmethod
    def of(cls, terms: list[tuple[object, np.ndarray, bool]]) -> ForceSet:
        """From ``(compiled function, parameter vector, conservative)`` per term."""
        index = np.zeros((len(terms), X_COLUMNS), dtype=np.int64)
        chunks = []
        offset = 0
        for k, (function, params, conservative) in enumerate(terms):
            p = np.ascontiguousarray(params, dtype=np.float64).reshape(-1)
            index[k, :3] = function_address(function)
            index[k, X_OFFSET] = offset
            index[k, X_SIZE] = p.size
            index[k, X_CONSERVATIVE] = 1 if conservative else 0
            index[k, X_EVERY] = 1
            chunks.append(p)
            offset += p.size
        data = np.concatenate(chunks) if chunks else np.zeros(1)
        return cls(data if data.size else np.zeros(1), index)

    def with_slow_steps(self, every: int) -> ForceSet:
        """The same terms with the non-conservative ones evaluated every ``every`` steps
        of the explicit scheme (the multirate kick; the IMEX scheme evaluates every term
        every step)."""
        rows = self.rows.copy()
        rows[rows[:, X_CONSERVATIVE] == 0, X_EVERY] = max(1, int(every))
        return ForceSet(self.data, rows)


def no_forces() -> ForceSet:
    """No force term configured (the paper's runs)."""
    return ForceSet.of([])


def function_address(function) -> tuple[int, int, int]:
    """(C wrapper, Python object, native) addresses of a numba function compiled for
    :data:`FORCE_SIGNATURE` (compiled here on first use, from numba's cache)."""
    if FORCE_SIGNATURE.args not in function.overloads:
        function.compile(FORCE_SIGNATURE.args)
    return (
        _get_wrapper_address(function, FORCE_SIGNATURE),
        id(function),
        _get_jit_address(function, FORCE_SIGNATURE),
    )


@intrinsic
def _force_function(typingctx, c_addr, py_addr, jit_addr):
    """A first-class function of :data:`FORCE_SIGNATURE` from its three addresses."""

    def codegen(context, builder, signature, args):
        value = cgutils.create_struct_proxy(FORCE_FUNCTION)(context, builder)
        voidptr = context.get_value_type(types.voidptr)
        value.c_addr = builder.inttoptr(args[0], voidptr)
        value.py_addr = builder.inttoptr(args[1], voidptr)
        value.jit_addr = builder.inttoptr(args[2], voidptr)
        return value._getvalue()

    return FORCE_FUNCTION(types.int64, types.int64, types.int64), codegen


@njit(cache=True)
def call_terms(t, data, index, pos, vel, mass, m, out, jac_r, jac_v, flags, which):
    """Call every term (``which`` = -1), only the conservative ones (1) or only the
    non-conservative ones (0) with ``flags``; returns the sum of what they return."""
    total = 0.0
    for k in range(index.shape[0]):
        if which >= 0 and index[k, X_CONSERVATIVE] != which:
            continue
        f = _force_function(index[k, X_C_ADDR], index[k, X_PY_ADDR], index[k, X_JIT_ADDR])
        off = index[k, X_OFFSET]
        p = data[off : off + index[k, X_SIZE]]
        total += f(t, p, pos, vel, mass, m, out, jac_r, jac_v, flags)
    return total


@njit(cache=True)
def add_forces(t, data, index, pos, vel, mass, m, out, out_nc):
    """Add every term's force on nodes 0..m into ``out`` (the explicit force pass); with a
    non-conservative term, ``out_nc`` (rows 0..m) is set to the non-conservative terms'
    share (the stepper's work accounting)."""
    ndim = pos.shape[1]
    dummy = np.zeros((1, ndim * ndim))
    if not has_nonconservative(index):
        call_terms(t, data, index, pos, vel, mass, m, out, dummy, dummy, F_FORCE, -1)
        return
    for j in range(m + 1):
        for c in range(ndim):
            out_nc[j, c] = 0.0
    call_terms(t, data, index, pos, vel, mass, m, out_nc, dummy, dummy, F_FORCE, 0)
    call_terms(t, data, index, pos, vel, mass, m, out, dummy, dummy, F_FORCE, 1)
    for j in range(m + 1):
        for c in range(ndim):
            out[j, c] += out_nc[j, c]


@njit(cache=True)
def power_of(f, vel, m):
    """``sum_j f_j . v_j`` over nodes 0..m."""
    p = 0.0
    for j in range(m + 1):
        for c in range(f.shape[1]):
            p += f[j, c] * vel[j, c]
    return p


@njit(cache=True)
def forces_and_jacobians(t, data, index, pos, vel, mass, m, out, jac_r, jac_v):
    """``out``, ``jac_r``, ``jac_v`` (rows 0..m) set to the sum of every term's force and
    Jacobian blocks (the implicit force pass; ndim x ndim blocks, row-major)."""
    ndim = pos.shape[1]
    for j in range(m + 1):
        for c in range(ndim):
            out[j, c] = 0.0
        for i in range(ndim * ndim):
            jac_r[j, i] = 0.0
            jac_v[j, i] = 0.0
    call_terms(t, data, index, pos, vel, mass, m, out, jac_r, jac_v, F_FORCE | F_JACOBIAN, -1)


@njit(cache=True)
def nonconservative_power(t, data, index, pos, vel, mass, m):
    """Power ``sum_j f_j . v_j`` of the non-conservative terms (0 when there are none)."""
    dummy = np.zeros((1, pos.shape[1] ** 2))
    return call_terms(t, data, index, pos, vel, mass, m, dummy, dummy, dummy, F_POWER, 0)


@njit(cache=True)
def slow_steps(index):
    """Steps between two evaluations of the non-conservative terms in the explicit scheme
    (the largest ``X_EVERY`` of them; 1 without such terms)."""
    k = 1
    for i in range(index.shape[0]):
        if index[i, X_CONSERVATIVE] == 0 and index[i, X_EVERY] > k:
            k = index[i, X_EVERY]
    return k


@njit(cache=True)
def has_conservative(index):
    """True when a conservative term is configured."""
    for k in range(index.shape[0]):
        if index[k, X_CONSERVATIVE] != 0:
            return True
    return False


@njit(cache=True)
def has_nonconservative(index):
    """True when a non-conservative term is configured (its work is integrated)."""
    for k in range(index.shape[0]):
        if index[k, X_CONSERVATIVE] == 0:
            return True
    return False


@njit(cache=True)
def node_masses_of(m, length, dx, m_s):
    """The lumped masses of nodes 0..m (length n = m + 1 array)."""
    h = length - m * dx
    out = np.empty(m + 1)
    for j in range(m + 1):
        out[j] = node_mass(j, m, h, dx, m_s)
    return out


@njit(cache=True)
def potential_energy(t, data, index, pos, vel, m, length, dx, m_s):
    """Potential energy of the conservative terms at the state (the Hamiltonian's share)."""
    if index.shape[0] == 0:
        return 0.0
    mass = node_masses_of(m, length, dx, m_s)
    dummy = np.zeros((1, pos.shape[1] ** 2))
    return call_terms(t, data, index, pos, vel, mass, m, dummy, dummy, dummy, F_POTENTIAL, 1)

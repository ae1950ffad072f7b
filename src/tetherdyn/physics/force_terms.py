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
  IMEX scheme's implicit path integrates it into the work, so that H(t) - H(0) = work; the
  multirate kick accounts the work of its impulses instead).

It returns 0.0 for the flags it does not serve, and must not touch ``out``, ``jac_r``,
``jac_v`` unless asked.  Forces are in force units (not per unit mass).

A :class:`ForceSet` holds every configured term: ``data``, the terms' parameter vectors
one after the other (tables of data are arrays of any length there), and ``rows``, one
int64 row per term: the three function addresses, the offset and length of its
parameters in ``data``, its conservative flag and, for a non-conservative term, the
number of steps k between two of its evaluations (``X_EVERY``; k >= 1: the multirate kick of
docs/model.md section 4.14, the force applied as an impulse of k dt every k-th step, in
both schemes; 0: the IMEX scheme takes it implicitly at every step, with its Jacobian
blocks, for a stiff force; the explicit scheme evaluates it at every step;
:meth:`ForceSet.with_slow_steps`) and its work slot (``X_SLOT``): the non-conservative
terms in order get the slots 0 .. :data:`WORK_SLOTS` - 1 (the last one shared by any
further terms), each stepper integrates each slot's work separately
(``SCALARS.term_work`` + slot) besides their sum (``SCALARS.force_work``).  With no term
configured the steppers receive None for both
(:meth:`tetherdyn.numerics.schemes.Scheme.advance`), and numba compiles a variant of them
with every force branch removed: the paper's runs execute the code they ran before this
interface existed (bit-identical, and as fast).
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
X_EVERY = 6  # steps between two evaluations of a non-conservative term (0: implicit, IMEX)
X_SLOT = 7  # the work slot of a non-conservative term (-1: conservative)
X_COLUMNS = 8

#: Work slots: the non-conservative terms' works are integrated one per slot, in the order
#: of the terms (the last slot shared by a fifth and further terms).
WORK_SLOTS = 4

# the terms a call selects (``which`` of :func:`call_terms`)
ALL_TERMS = -1
NONCONSERVATIVE = 0
CONSERVATIVE = 1
#: the IMEX step's own terms: the conservative ones and the implicit non-conservative ones
IN_STEP = 2
#: the non-conservative terms of the multirate kick (``X_EVERY`` >= 1)
KICKED = 3
#: the non-conservative terms the IMEX step takes implicitly (``X_EVERY`` = 0)
IMPLICIT = 4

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
        slot = 0
        for k, (function, params, conservative) in enumerate(terms):
            p = np.ascontiguousarray(params, dtype=np.float64).reshape(-1)
            index[k, :3] = function_address(function)
            index[k, X_OFFSET] = offset
            index[k, X_SIZE] = p.size
            index[k, X_CONSERVATIVE] = 1 if conservative else 0
            index[k, X_EVERY] = 1
            index[k, X_SLOT] = -1 if conservative else min(slot, WORK_SLOTS - 1)
            slot += 0 if conservative else 1
            chunks.append(p)
            offset += p.size
        data = np.concatenate(chunks) if chunks else np.zeros(1)
        return cls(data if data.size else np.zeros(1), index)

    def with_slow_steps(self, every: int) -> ForceSet:
        """The same terms with the non-conservative ones evaluated every ``every`` steps
        (the multirate kick); ``every`` = 0: taken implicitly at every IMEX step, with
        their Jacobian blocks (the explicit scheme evaluates them at every step then)."""
        rows = self.rows.copy()
        rows[rows[:, X_CONSERVATIVE] == 0, X_EVERY] = max(0, int(every))
        return ForceSet(self.data, rows)

    @property
    def slots_used(self) -> int:
        """Number of work slots in use (0 without a non-conservative term)."""
        nc = self.rows[:, X_SLOT]
        return int(nc.max()) + 1 if nc.size and nc.max() >= 0 else 0

    def slot_of(self, k: int) -> int | None:
        """Work slot of term k when the term has it alone (its work is separable), else
        None (a conservative term, or a slot shared past :data:`WORK_SLOTS` terms)."""
        s = int(self.rows[k, X_SLOT])
        if s < 0 or int(np.count_nonzero(self.rows[:, X_SLOT] == s)) != 1:
            return None
        return s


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


@njit(cache=True, inline="always")
def selected(index, k, which):
    """Whether term k is among ``which``: :data:`ALL_TERMS`, :data:`CONSERVATIVE`,
    :data:`NONCONSERVATIVE`, :data:`IN_STEP` (conservative, or non-conservative with
    ``X_EVERY`` = 0), :data:`IMPLICIT` (non-conservative with ``X_EVERY`` = 0) or
    :data:`KICKED` (non-conservative with ``X_EVERY`` >= 1)."""
    if which == ALL_TERMS:
        return True
    conservative = index[k, X_CONSERVATIVE] != 0
    if which == CONSERVATIVE:
        return conservative
    if which == NONCONSERVATIVE:
        return not conservative
    if which == IN_STEP:
        return conservative or index[k, X_EVERY] == 0
    if which == IMPLICIT:
        return not conservative and index[k, X_EVERY] == 0
    return not conservative and index[k, X_EVERY] >= 1


@njit(cache=True, inline="always")
def _call_one(k, t, data, index, pos, vel, mass, m, out, jac_r, jac_v, flags):
    f = _force_function(index[k, X_C_ADDR], index[k, X_PY_ADDR], index[k, X_JIT_ADDR])
    off = index[k, X_OFFSET]
    p = data[off : off + index[k, X_SIZE]]
    return f(t, p, pos, vel, mass, m, out, jac_r, jac_v, flags)


@njit(cache=True)
def call_terms(t, data, index, pos, vel, mass, m, out, jac_r, jac_v, flags, which):
    """Call the terms ``which`` selects (:func:`selected`; -1: every term, 1: the
    conservative ones, 0: the non-conservative ones) with ``flags``; returns the sum of
    what they return."""
    total = 0.0
    for k in range(index.shape[0]):
        if not selected(index, k, which):
            continue
        total += _call_one(k, t, data, index, pos, vel, mass, m, out, jac_r, jac_v, flags)
    return total


@njit(cache=True)
def slot_forces(t, data, index, pos, vel, mass, m, out, dummy, which):
    """The force of each term ``which`` selects added into ``out[slot]`` (rows 0..m; ``out``
    (slots, n, ndim)), slot = the term's ``X_SLOT``: the non-conservative terms' forces one
    work slot apart."""
    for k in range(index.shape[0]):
        if not selected(index, k, which):
            continue
        _call_one(
            k, t, data, index, pos, vel, mass, m, out[index[k, X_SLOT]], dummy, dummy, F_FORCE
        )


@njit(cache=True)
def slot_power(t, data, index, pos, vel, mass, m, dummy, which, out):
    """``out[slot]`` = the power ``sum_j f_j . v_j`` of the terms ``which`` selects, per
    work slot (slots without such a term: 0)."""
    for s in range(out.shape[0]):
        out[s] = 0.0
    for k in range(index.shape[0]):
        if not selected(index, k, which):
            continue
        out[index[k, X_SLOT]] += _call_one(
            k, t, data, index, pos, vel, mass, m, dummy, dummy, dummy, F_POWER
        )


@njit(cache=True)
def has_selected(index, which):
    """True when a term ``which`` selects is configured."""
    for k in range(index.shape[0]):
        if selected(index, k, which):
            return True
    return False


@njit(cache=True)
def slot_count(index):
    """Work slots in use: the largest ``X_SLOT`` + 1 (0 without a non-conservative term)."""
    n = 0
    for k in range(index.shape[0]):
        if index[k, X_SLOT] + 1 > n:
            n = index[k, X_SLOT] + 1
    return n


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
    selected_forces_and_jacobians(t, data, index, pos, vel, mass, m, out, jac_r, jac_v, -1)


@njit(cache=True)
def selected_forces_and_jacobians(t, data, index, pos, vel, mass, m, out, jac_r, jac_v, which):
    """:func:`forces_and_jacobians` of the terms ``which`` selects (:func:`selected`)."""
    ndim = pos.shape[1]
    for j in range(m + 1):
        for c in range(ndim):
            out[j, c] = 0.0
        for i in range(ndim * ndim):
            jac_r[j, i] = 0.0
            jac_v[j, i] = 0.0
    call_terms(t, data, index, pos, vel, mass, m, out, jac_r, jac_v, F_FORCE | F_JACOBIAN, which)


@njit(cache=True)
def nonconservative_power(t, data, index, pos, vel, mass, m):
    """Power ``sum_j f_j . v_j`` of the non-conservative terms (0 when there are none)."""
    dummy = np.zeros((1, pos.shape[1] ** 2))
    return call_terms(t, data, index, pos, vel, mass, m, dummy, dummy, dummy, F_POWER, 0)


@njit(cache=True)
def slow_steps(index):
    """Steps k between two multirate kicks of the non-conservative terms (the largest
    ``X_EVERY`` of them; 1 without such terms or when all are implicit, ``X_EVERY`` = 0)."""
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

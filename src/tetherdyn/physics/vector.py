"""The number of space dimensions and small fixed-size vector helpers for the kernels.

Every node array of the kernels (positions, velocities, forces, accelerations) has a
component axis of length ndim: 2 for a planar run (X along the local vertical, Y along the
orbital velocity) or 3 (Z along the orbit normal, docs/model_3d.md), and every per-node
operation loops over it.  The dimension is a compile-time specialization per run, not a
module constant: a kernel takes a ``proto`` zero tuple (:data:`ZERO2` or :data:`ZERO3`)
and derives every tuple it carries from it, so numba compiles a planar and a 3-D machine
code from the same source.  The out-of-plane terms appear only where ``len(proto) == 3``
(a constant of the specialization), so the planar specialization runs the arithmetic it
always ran.  :data:`NDIM` (2) and :data:`ZERO` remain the planar defaults of the
functions that exist only in the planar form (the IMEX scheme's tangent blocks).

Vectors and small matrices that a kernel carries from one node to the next (the block
recurrences of the IMEX factorization and substitutions) are numba tuples: a tuple's
length is part of its type, so numba compiles a specialization per size, the loops over
its components have constant trip counts and are unrolled, and the components live in
registers (``tuple_setitem`` returns the tuple with one component replaced).  A function
that takes a ``proto`` tuple (:data:`ZERO`, or any tuple of zeros of the wanted length)
works for that length: this is how the block solver is tested with blocks of 3 while the
model runs with 2.  Matrices are flat tuples or array rows in row-major order,
``M[a * n + b]``.

The dot products are summed from the first term, ``x[0] y[0] + x[1] y[1] + ...``, and the
fused ones nest from the last column in, ``fma(x[0], y[0], fma(x[1], y[1], ...))``: the
order of the hand-written two-component code they replaced, so results are unchanged.
"""

from __future__ import annotations

from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.core.datamodel import models
from numba.core.imputils import impl_ret_borrowed
from numba.cpython.unsafe.tuple import tuple_setitem
from numba.extending import intrinsic, overload, register_model
from numba.np.arrayobj import make_array, populate_array

#: Number of space dimensions of a planar run (the default of the planar-only functions).
NDIM = 2
#: Zero vectors of the planar and the three-dimensional specializations.
ZERO2 = (0.0, 0.0)
ZERO3 = (0.0, 0.0, 0.0)
#: Zero vector and zero NDIM x NDIM matrix (flat, row-major) as tuples.
ZERO = (0.0,) * NDIM
ZERO_MAT = (0.0,) * (NDIM * NDIM)
#: Zero tuple for the transverse components of the tether frame (NDIM - 1 of them).
ZERO_T = (0.0,) * (NDIM - 1)

__all__ = [
    "NDIM",
    "VEC4",
    "ZERO",
    "ZERO2",
    "ZERO3",
    "ZERO_MAT",
    "ZERO_T",
    "dot_fma",
    "flat",
    "fma",
    "load",
    "matmul_fma",
    "matvec",
    "matvec_acc",
    "matvec_plain",
    "proto_of",
    "row",
    "row_as",
    "store",
    "tuple_setitem",
    "v4_add",
    "v4_fill",
    "v4_fma",
    "v4_lane",
    "v4_load",
    "v4_load3",
    "v4_matmul_cm",
    "v4_matvec",
    "v4_matvec_acc",
    "v4_mul",
    "v4_of",
    "v4_splat",
    "v4_store",
    "v4_store3",
    "v4_store_cm",
    "v4_sub",
    "zero_mat",
    "zero_of_transverse",
]


@intrinsic
def _fma_intrinsic(typingctx, a, b, c):
    """a * b + c rounded once (LLVM's llvm.fma: the FMA instruction where there is one)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        f64 = ir.DoubleType()
        fnty = ir.FunctionType(f64, [f64, f64, f64])
        fn = builder.module.declare_intrinsic("llvm.fma", [f64], fnty)
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True, inline="always")
def fma(a, b, c):
    """Fused a * b + c.  Explicit, so the machine code (and the last bits) do not depend
    on the compiler's choices: the substitutions are latency-bound chains, and a fused
    multiply-add shortens each link by one rounding step."""
    return _fma_intrinsic(float(a), float(b), float(c))


@intrinsic
def flat(typingctx, arr):
    """The 1-D view of all entries of a C-contiguous array (``arr.reshape(-1)``).

    The same view as ``reshape(-1)``, built from the array's own data pointer and size:
    numba's general ``reshape`` calls a runtime helper (``numba_attempt_nocopy_reshape``)
    on every call, which the IMEX scheme's passes did some fifty times a step (about 5 %
    of its instructions); this is a handful of instructions, in line.
    """
    if not isinstance(arr, types.Array) or arr.layout != "C":
        return None
    view = arr.copy(ndim=1, layout="C")

    def codegen(context, builder, signature, args):
        (aryty,) = signature.args
        src = make_array(aryty)(context, builder, args[0])
        out = make_array(view)(context, builder)
        populate_array(
            out,
            data=src.data,
            shape=cgutils.pack_array(builder, [src.nitems]),
            strides=cgutils.pack_array(builder, [src.itemsize]),
            itemsize=src.itemsize,
            meminfo=src.meminfo,
            parent=src.parent,
        )
        return impl_ret_borrowed(context, builder, view, out._getvalue())

    return view(arr), codegen


@njit(cache=True, inline="always")
def load(arr, i, proto):
    """The tuple ``(arr[i], arr[i + 1], ...)`` of the length of ``proto`` (a flat array)."""
    out = proto
    for a in range(len(proto)):
        out = tuple_setitem(out, a, arr[i + a])
    return out


@njit(cache=True, inline="always")
def row(arr, j):
    """Row j of an (n, NDIM) node array as an NDIM tuple (planar)."""
    out = ZERO
    for c in range(NDIM):
        out = tuple_setitem(out, c, arr[j, c])
    return out


@njit(cache=True, inline="always")
def row_as(arr, j, proto):
    """Row j of an (n, ndim) node array as a tuple of the length of ``proto``."""
    out = proto
    for c in range(len(proto)):
        out = tuple_setitem(out, c, arr[j, c])
    return out


def zero_mat(proto):  # pragma: no cover - compiled only (the overload below)
    """The zero n x n matrix (flat tuple of n^2) for the zero tuple ``proto`` of length n."""
    raise NotImplementedError("zero_mat is compiled only (numba)")


def zero_of_transverse(t):  # pragma: no cover - compiled only (the overload below)
    """``(zero vector, zero matrix)`` of ndim = len(t) + 1 for transverse slopes ``t``."""
    raise NotImplementedError("zero_of_transverse is compiled only (numba)")


def _count(tup) -> int:
    return int(tup.count) if isinstance(tup, types.UniTuple) else len(tup.types)


@overload(zero_mat, inline="always")
def _zero_mat_overload(proto):
    z = (0.0,) * (_count(proto) ** 2)

    def impl(proto):
        return z

    return impl


@overload(zero_of_transverse, inline="always")
def _zero_of_transverse_overload(t):
    n = _count(t) + 1
    zv = (0.0,) * n
    zm = (0.0,) * (n * n)

    def impl(t):
        return zv, zm

    return impl


def proto_of(ndim: int) -> tuple[float, ...]:
    """The zero tuple of the specialization for ``ndim`` (2 or 3) space dimensions."""
    if ndim == 2:
        return ZERO2
    if ndim == 3:
        return ZERO3
    raise ValueError(f"ndim must be 2 or 3, not {ndim}")


@njit(cache=True, inline="always")
def store(arr, i, x):
    """``arr[i + a] = x[a]`` for every component of the tuple ``x`` (a flat array)."""
    for a in range(len(x)):
        arr[i + a] = x[a]


@njit(cache=True, inline="always")
def matvec(mat, i, x):
    """``M x`` for the n x n matrix stored row-major at ``mat[i:]``, n = len(x), fused:
    row a is ``fma(M[a,0], x[0], fma(M[a,1], x[1], ... M[a,n-1] x[n-1]))``."""
    n = len(x)
    if n == 3:  # written out (the same arithmetic), so that the tuples stay in registers
        k = n - 1  # (a non-literal index: the planar specialization types this branch too)
        x0, x1, x2 = x[0], x[1], x[k]
        out = tuple_setitem(x, 0, fma(mat[i], x0, fma(mat[i + 1], x1, mat[i + 2] * x2)))
        out = tuple_setitem(out, 1, fma(mat[i + 3], x0, fma(mat[i + 4], x1, mat[i + 5] * x2)))
        return tuple_setitem(out, k, fma(mat[i + 6], x0, fma(mat[i + 7], x1, mat[i + 8] * x2)))
    out = x
    for a in range(n):
        t = mat[i + a * n + n - 1] * x[n - 1]
        for bb in range(1, n):
            b = n - 1 - bb
            t = fma(mat[i + a * n + b], x[b], t)
        out = tuple_setitem(out, a, t)
    return out


@njit(cache=True, inline="always")
def matvec_plain(mat, i, x):
    """``M x`` (M as in :func:`matvec`) with separate roundings: ``M[a,0] x[0] + M[a,1] x[1] + ...``."""
    n = len(x)
    if n == 3:  # written out (the same arithmetic)
        k = n - 1
        x0, x1, x2 = x[0], x[1], x[k]
        out = tuple_setitem(x, 0, mat[i] * x0 + mat[i + 1] * x1 + mat[i + 2] * x2)
        out = tuple_setitem(out, 1, mat[i + 3] * x0 + mat[i + 4] * x1 + mat[i + 5] * x2)
        return tuple_setitem(out, k, mat[i + 6] * x0 + mat[i + 7] * x1 + mat[i + 8] * x2)
    out = x
    for a in range(n):
        t = mat[i + a * n] * x[0]
        for b in range(1, n):
            t += mat[i + a * n + b] * x[b]
        out = tuple_setitem(out, a, t)
    return out


@njit(cache=True, inline="always")
def matvec_acc(mat, i, x, acc):
    """``acc + M x`` (M as in :func:`matvec`), fused: ``fma(M[a,0], x[0], fma(..., acc[a]))``."""
    n = len(x)
    if n == 3:  # written out (the same arithmetic)
        k = n - 1
        x0, x1, x2 = x[0], x[1], x[k]
        r0 = fma(mat[i], x0, fma(mat[i + 1], x1, fma(mat[i + 2], x2, acc[0])))
        r1 = fma(mat[i + 3], x0, fma(mat[i + 4], x1, fma(mat[i + 5], x2, acc[1])))
        r2 = fma(mat[i + 6], x0, fma(mat[i + 7], x1, fma(mat[i + 8], x2, acc[k])))
        return tuple_setitem(tuple_setitem(tuple_setitem(acc, 0, r0), 1, r1), k, r2)
    out = acc
    for a in range(n):
        t = acc[a]
        for bb in range(n):
            b = n - 1 - bb
            t = fma(mat[i + a * n + b], x[b], t)
        out = tuple_setitem(out, a, t)
    return out


@njit(cache=True, inline="always")
def matmul_fma(x, y, proto_mat, n):
    """The n x n product ``X Y`` of two flat row-major tuples, each entry fused as
    ``fma(X[a,0], Y[0,b], fma(X[a,1], Y[1,b], ... X[a,n-1] Y[n-1,b]))``."""
    if n == 3:  # written out (the same arithmetic), so that the tuples stay in registers
        return _matmul3(x, y)
    out = proto_mat
    for a in range(n):
        for b in range(n):
            t = x[a * n + n - 1] * y[(n - 1) * n + b]
            for kk in range(1, n):
                k = n - 1 - kk
                t = fma(x[a * n + k], y[k * n + b], t)
            out = tuple_setitem(out, a * n + b, t)
    return out


@njit(cache=True, inline="always")
def _matmul3(x, y):
    """:func:`matmul_fma` for n = 3, written out; indices offset by ``len(x) - 9`` (0 here)
    so that the planar specialization, which types this too, sees no literal out of range."""
    o = len(x) - 9
    out = x
    t = fma(x[o + 0], y[o + 0], fma(x[o + 1], y[o + 3], x[o + 2] * y[o + 6]))
    out = tuple_setitem(out, o + 0, t)
    t = fma(x[o + 0], y[o + 1], fma(x[o + 1], y[o + 4], x[o + 2] * y[o + 7]))
    out = tuple_setitem(out, o + 1, t)
    t = fma(x[o + 0], y[o + 2], fma(x[o + 1], y[o + 5], x[o + 2] * y[o + 8]))
    out = tuple_setitem(out, o + 2, t)
    t = fma(x[o + 3], y[o + 0], fma(x[o + 4], y[o + 3], x[o + 5] * y[o + 6]))
    out = tuple_setitem(out, o + 3, t)
    t = fma(x[o + 3], y[o + 1], fma(x[o + 4], y[o + 4], x[o + 5] * y[o + 7]))
    out = tuple_setitem(out, o + 4, t)
    t = fma(x[o + 3], y[o + 2], fma(x[o + 4], y[o + 5], x[o + 5] * y[o + 8]))
    out = tuple_setitem(out, o + 5, t)
    t = fma(x[o + 6], y[o + 0], fma(x[o + 7], y[o + 3], x[o + 8] * y[o + 6]))
    out = tuple_setitem(out, o + 6, t)
    t = fma(x[o + 6], y[o + 1], fma(x[o + 7], y[o + 4], x[o + 8] * y[o + 7]))
    out = tuple_setitem(out, o + 7, t)
    t = fma(x[o + 6], y[o + 2], fma(x[o + 7], y[o + 5], x[o + 8] * y[o + 8]))
    out = tuple_setitem(out, o + 8, t)
    return out


@njit(cache=True, inline="always")
def dot_fma(x, y):
    """``fma(x[0], y[0], fma(x[1], y[1], ... x[n-1] y[n-1]))`` for two tuples."""
    n = len(x)
    t = x[n - 1] * y[n - 1]
    for kk in range(1, n):
        k = n - 1 - kk
        t = fma(x[k], y[k], t)
    return t


# ---------------------------------------------------------------- four-lane vectors (3-D)
class Vec4Type(types.Type):
    """A vector of four float64 lanes, LLVM's ``<4 x double>`` (one AVX register): the 3-D
    substitutions carry a 3-vector in lanes 0-2 (lane 3 unused)."""

    def __init__(self) -> None:
        super().__init__(name="Vec4")


VEC4 = Vec4Type()
_VEC4 = ir.VectorType(ir.DoubleType(), 4)
_I32 = ir.IntType(32)


@register_model(Vec4Type)
class _Vec4Model(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _VEC4)


@intrinsic
def v4_fma(typingctx, a, b, c):
    """Lane by lane fused ``a * b + c`` (one vector FMA; each lane rounded as :func:`fma`)."""
    if not all(isinstance(t, Vec4Type) for t in (a, b, c)):
        return None

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(_VEC4, [_VEC4, _VEC4, _VEC4])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.fma.v4f64")
        return builder.call(fn, list(args))

    return VEC4(VEC4, VEC4, VEC4), codegen


def _v4_lanewise(name: str, op: str, symbol: str):
    """The intrinsic ``name(a, b)``: lane by lane ``a <symbol> b``, one vector instruction
    (LLVM's ``op``: ``fmul``, ``fadd``, ``fsub``)."""

    def typer(typingctx, a, b):
        if not all(isinstance(t, Vec4Type) for t in (a, b)):
            return None

        def codegen(context, builder, signature, args):
            return getattr(builder, op)(args[0], args[1])

        return VEC4(VEC4, VEC4), codegen

    typer.__name__ = typer.__qualname__ = name
    typer.__doc__ = f"Lane by lane ``a {symbol} b``."
    return intrinsic(typer)


v4_mul = _v4_lanewise("v4_mul", "fmul", "*")
v4_add = _v4_lanewise("v4_add", "fadd", "+")
v4_sub = _v4_lanewise("v4_sub", "fsub", "-")


@intrinsic
def v4_splat(typingctx, v, lane):
    """Every lane set to lane ``lane`` (an integer literal) of ``v``."""
    if not (isinstance(v, Vec4Type) and isinstance(lane, types.IntegerLiteral)):
        return None
    k = int(lane.literal_value)

    def codegen(context, builder, signature, args):
        mask = ir.Constant(ir.VectorType(_I32, 4), [k, k, k, k])
        return builder.shuffle_vector(args[0], ir.Constant(_VEC4, ir.Undefined), mask)

    return VEC4(v, lane), codegen


@intrinsic
def v4_lane(typingctx, v, lane):
    """Lane ``lane`` of ``v`` (a float)."""
    if not (isinstance(v, Vec4Type) and isinstance(lane, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        idx = context.cast(builder, args[1], signature.args[1], types.int32)
        return builder.extract_element(args[0], idx)

    return types.float64(v, lane), codegen


@intrinsic
def v4_of(typingctx, x0, x1, x2):
    """The vector ``(x0, x1, x2, 0)``."""
    if not all(isinstance(t, types.Float) for t in (x0, x1, x2)):
        return None
    sig = VEC4(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        vec = ir.Constant(_VEC4, [0.0, 0.0, 0.0, 0.0])
        for k in range(3):
            vec = builder.insert_element(vec, args[k], ir.Constant(_I32, k))
        return vec

    return sig, codegen


def _flat_f8(arr) -> bool:
    return (
        isinstance(arr, types.Array)
        and arr.ndim == 1
        and arr.layout == "C"
        and arr.dtype == types.float64
    )


@intrinsic
def v4_load(typingctx, arr, i):
    """``(arr[i], arr[i + 1], arr[i + 2], arr[i + 3])`` of a flat C-contiguous float64 array,
    one vector load (no bounds check: the caller keeps ``i + 3`` inside the array)."""
    if not (_flat_f8(arr) and isinstance(i, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        aryty, ity = signature.args
        ary = make_array(aryty)(context, builder, args[0])
        idx = context.cast(builder, args[1], ity, types.intp)
        ptr = builder.bitcast(builder.gep(ary.data, [idx]), _VEC4.as_pointer())
        return builder.load(ptr, align=8, typ=_VEC4)

    return VEC4(arr, i), codegen


@intrinsic
def v4_store(typingctx, arr, i, v):
    """``arr[i:i + 4] = v`` (all four lanes) in one vector store (no bounds check: the
    caller keeps ``i + 3`` inside the array and writes ``arr[i + 3]`` again after)."""
    if not (_flat_f8(arr) and isinstance(i, types.Integer) and isinstance(v, Vec4Type)):
        return None

    def codegen(context, builder, signature, args):
        aryty, ity, _ = signature.args
        ary = make_array(aryty)(context, builder, args[0])
        idx = context.cast(builder, args[1], ity, types.intp)
        ptr = builder.bitcast(builder.gep(ary.data, [idx]), _VEC4.as_pointer())
        builder.store(args[2], ptr, align=8)
        return context.get_dummy_value()

    return types.none(arr, i, v), codegen


@intrinsic
def v4_fill(typingctx, x):
    """The vector with every lane ``x``."""
    if not isinstance(x, types.Float):
        return None

    def codegen(context, builder, signature, args):
        vec = builder.insert_element(
            ir.Constant(_VEC4, ir.Undefined), args[0], ir.Constant(_I32, 0)
        )
        mask = ir.Constant(ir.VectorType(_I32, 4), [0, 0, 0, 0])
        return builder.shuffle_vector(vec, ir.Constant(_VEC4, ir.Undefined), mask)

    return VEC4(types.float64), codegen


@njit(cache=True, inline="always")
def v4_load3(arr, i):
    """``(arr[i], arr[i + 1], arr[i + 2], 0)`` (reads only the three)."""
    return v4_of(arr[i], arr[i + 1], arr[i + 2])


@njit(cache=True, inline="always")
def v4_store3(arr, i, v):
    """``arr[i + a] = v[a]`` for lanes a = 0, 1, 2."""
    arr[i] = v4_lane(v, 0)
    arr[i + 1] = v4_lane(v, 1)
    arr[i + 2] = v4_lane(v, 2)


@njit(cache=True, inline="always")
def v4_matvec_acc(mat, i, x, acc):
    """``acc + M x`` for the 3 x 3 block M stored column-major at ``mat[i:i + 9]`` (lane a:
    ``fma(M[a,0], x0, fma(M[a,1], x1, fma(M[a,2], x2, acc_a)))``, the rounding of
    :func:`matvec_acc`); reads ``mat[i + 9]`` as well (lane 3), so it must exist."""
    c0 = v4_load(mat, i)
    c1 = v4_load(mat, i + 3)
    c2 = v4_load(mat, i + 6)
    t = v4_fma(c2, v4_splat(x, 2), acc)
    t = v4_fma(c1, v4_splat(x, 1), t)
    return v4_fma(c0, v4_splat(x, 0), t)


@njit(cache=True, inline="always")
def v4_matvec(mat, i, x):
    """``M x`` (M as in :func:`v4_matvec_acc`): lane a ``fma(M[a,0], x0, fma(M[a,1], x1,
    M[a,2] x2))``, the rounding of :func:`matvec`."""
    c0 = v4_load(mat, i)
    c1 = v4_load(mat, i + 3)
    c2 = v4_load(mat, i + 6)
    t = v4_mul(c2, v4_splat(x, 2))
    t = v4_fma(c1, v4_splat(x, 1), t)
    return v4_fma(c0, v4_splat(x, 0), t)


@njit(cache=True, inline="always")
def v4_matmul_cm(a0, a1, a2, bm, i):
    """The columns of ``A B`` for A given by its three column vectors and B stored
    column-major at ``bm[i:i + 9]`` (its entries broadcast from memory): column c is
    ``fma(a0, B[0,c], fma(a1, B[1,c], a2 B[2,c]))``, the rounding of :func:`matmul_fma`."""
    c0 = v4_fma(a0, v4_fill(bm[i]), v4_fma(a1, v4_fill(bm[i + 1]), v4_mul(a2, v4_fill(bm[i + 2]))))
    c1 = v4_fma(
        a0, v4_fill(bm[i + 3]), v4_fma(a1, v4_fill(bm[i + 4]), v4_mul(a2, v4_fill(bm[i + 5])))
    )
    c2 = v4_fma(
        a0, v4_fill(bm[i + 6]), v4_fma(a1, v4_fill(bm[i + 7]), v4_mul(a2, v4_fill(bm[i + 8])))
    )
    return c0, c1, c2


@njit(cache=True, inline="always")
def v4_store_cm(arr, i, c0, c1, c2):
    """Store three column vectors column-major at ``arr[i:i + 9]`` (writes only those nine)."""
    v4_store(arr, i, c0)
    v4_store(arr, i + 3, c1)
    v4_store3(arr, i + 6, c2)

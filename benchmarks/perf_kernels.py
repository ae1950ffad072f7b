"""Where the IMEX kernels spend their time: Linux ``perf`` samples on numba's machine code.

    perf record -o k3.data python benchmarks/perf_kernels.py record --ndim 3 [--calls 1500]
    python benchmarks/perf_kernels.py report k3.data --ndim 3 [--function advance_imex_nd]

``record`` compiles the kernels afresh (a private, empty numba cache: code loaded from the
cache cannot be inspected), writes perf's symbol map ``perf-<pid>.map`` (in the temporary
directory, where perf reads it) so that ``perf report`` names the
compiled functions, dumps their machine code to ``perf_code<ndim>.pkl`` (read from memory),
and then advances the warmed stationkeeping state of ``benchmarks/kernel_3d.py`` (100 km,
planar or with out-of-plane motion) ``--calls`` times 200 steps.  The compile takes most of
the samples; the counts below are only those in the compiled functions.

``report`` prints the samples per compiled function and, for one function, the innermost
loops (backward jumps that enclose no other sampled loop) with their samples and their mix
of instructions (``...pd`` packed, ``...sd`` scalar), disassembled with ``objdump``.  A
loop of scalar instructions on node data is the first place to look.
"""

from __future__ import annotations

import argparse
import bisect
import collections
import ctypes
import gc
import os
import pickle
import re
import subprocess
import sys
import tempfile
import time


def _write_map_and_code(ndim: int) -> int:
    from numba.core.registry import CPUDispatcher

    entries = set()
    seen = set()
    for obj in gc.get_objects():
        if not isinstance(obj, CPUDispatcher):
            continue
        for cres in obj.overloads.values():
            lib = cres.library
            if id(lib) in seen:
                continue
            seen.add(id(lib))
            try:
                ir = lib.get_llvm_str()
            except Exception:  # pragma: no cover - cached code
                continue
            for name in re.findall(r'^define [^@]*@"?([^"( ]+)"?\(', ir, re.M):
                try:
                    addr = lib.get_pointer_to_function(name)
                except Exception:  # pragma: no cover
                    continue
                if addr:
                    entries.add((addr, name))
    ordered = sorted(entries)
    code = {}
    with open(os.path.join(tempfile.gettempdir(), f"perf-{os.getpid()}.map"), "w") as fh:
        for k, (addr, name) in enumerate(ordered):
            size = ordered[k + 1][0] - addr if k + 1 < len(ordered) else 0x10000
            size = min(size, 0x100000)
            fh.write(f"{addr:x} {size:x} {name}\n")
            if "tetherdyn" in name:
                code[name] = (addr, ctypes.string_at(addr, min(size, 0x40000)))
    with open(f"perf_code{ndim}.pkl", "wb") as fh:
        pickle.dump(code, fh)
    return len(ordered)


def record(ndim: int, calls: int) -> None:
    if not os.environ.get("NUMBA_CACHE_DIR", "").startswith(tempfile.gettempdir()):
        env = dict(os.environ, NUMBA_CACHE_DIR=tempfile.mkdtemp(prefix="perf_kernels_"))
        os.execve(sys.executable, [sys.executable, *sys.argv], env)
    sys.path.insert(0, os.path.dirname(__file__))
    from kernel_3d import OUT_OF_PLANE, Case

    extra = ["initial.length=100km", *(OUT_OF_PLANE if ndim == 3 else [])]
    case = Case(extra, 60.0)
    case._advance(10)
    n = _write_map_and_code(ndim)
    t0 = time.perf_counter()
    for _ in range(calls):
        case._advance(200)
    print(f"{n} compiled functions mapped; {calls} x 200 steps in {time.perf_counter() - t0:.3f} s")


def _short(name: str) -> str:
    """``tetherdyn.numerics.imex.advance_imex_nd`` from the mangled name."""
    out, k = [], 3 if name.startswith("_ZN") else 0
    while k < len(name) and name[k].isdigit() and len(out) < 4:
        j = k
        while name[j].isdigit():
            j += 1
        n = int(name[k:j])
        out.append(name[j : j + n])
        k = j + n
    return ".".join(out) or name[:60]


def report(data: str, ndim: int, function: str | None) -> None:
    with open(f"perf_code{ndim}.pkl", "rb") as fh:
        code = pickle.load(fh)
    ranges = sorted((a, a + len(b), n) for n, (a, b) in code.items())
    starts = [r[0] for r in ranges]
    out = subprocess.run(
        ["perf", "script", "-i", data, "-F", "ip"], capture_output=True, text=True, check=True
    ).stdout
    per_fn: collections.Counter[str] = collections.Counter()
    per_ip: collections.Counter[tuple[str, int]] = collections.Counter()
    for line in out.split():
        try:
            ip = int(line, 16)
        except ValueError:
            continue
        k = bisect.bisect_right(starts, ip) - 1
        if k >= 0 and ip < ranges[k][1]:
            per_fn[ranges[k][2]] += 1
            per_ip[(ranges[k][2], ip - ranges[k][0])] += 1
    total = sum(per_fn.values())
    print(f"samples in the compiled functions: {total}")
    for name, c in per_fn.most_common(10):
        print(f"{c:8d} {100 * c / total:5.1f} %  {_short(name)}")
    if not function:
        return
    name = next(n for n, _ in per_fn.most_common() if function in n)
    offsets = [off for (n, off) in per_ip if n == name]
    with tempfile.NamedTemporaryFile(suffix=".bin") as fh:
        fh.write(code[name][1][: max(offsets) + 4096])
        fh.flush()
        dis = subprocess.run(
            ["objdump", "-D", "-b", "binary", "-m", "i386:x86-64", fh.name],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    rows = []
    for line in dis.splitlines():
        m = re.match(r"\s+([0-9a-f]+):\s+(?:[0-9a-f]{2} )+\s*(.*)", line)
        if m:
            off = int(m.group(1), 16)
            rows.append((off, per_ip.get((name, off), 0), m.group(2).strip()))
    loops = []
    for off, _, ins in rows:
        m = re.match(r"j\w+\s+0x([0-9a-f]+)", ins)
        if m and int(m.group(1), 16) < off and off - int(m.group(1), 16) < 4096:
            lo = int(m.group(1), 16)
            body = [(c, i) for o, c, i in rows if lo <= o <= off]
            loops.append((sum(c for c, _ in body), lo, off, body))
    inner = [
        a for a in loops if not any(b is not a and a[1] <= b[1] and b[2] <= a[2] for b in loops)
    ]
    print(f"\n{_short(name)}: innermost loops by samples")
    for s, lo, hi, body in sorted(inner, key=lambda x: -x[0])[:15]:
        ops = collections.Counter(i.split()[0] for _, i in body if i.startswith("v"))
        mix = ", ".join(f"{k} {v}" for k, v in ops.most_common(6))
        print(f"{s:7d}  {lo:6x}-{hi:6x}  {len(body):4d} instructions: {mix}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    rec = sub.add_parser("record")
    rec.add_argument("--ndim", type=int, choices=(2, 3), default=3)
    rec.add_argument("--calls", type=int, default=1500)
    rep = sub.add_parser("report")
    rep.add_argument("data")
    rep.add_argument("--ndim", type=int, choices=(2, 3), default=3)
    rep.add_argument("--function", default=None)
    args = ap.parse_args()
    if args.cmd == "record":
        record(args.ndim, args.calls)
    else:
        report(args.data, args.ndim, args.function)


if __name__ == "__main__":
    main()

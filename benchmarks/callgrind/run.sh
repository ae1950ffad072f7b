#!/usr/bin/env bash
# Instruction count of the stepping between simulated times T1 and T2 (callgrind).
#   benchmarks/callgrind/run.sh TREE TAG SCENARIO SCHEME DT T1 T2 [key=value ...]
# e.g. run.sh . sk-imex stationkeep imex 0.5 60 3600 initial.length=100km
# Runs the case once to warm the numba cache, then under callgrind (--dump-instr=yes, so
# `callgrind_annotate --inclusive=no OUT` gives the per-function breakdown), with the sources
# of TREE first on the path, and appends "TAG totals: N steps node_updates" to
# $CG_DIR/exp.txt (CG_DIR defaults to a cg folder in the temporary directory; PYTHON to this checkout's .venv).
set -euo pipefail
tree=$(cd "$1" && pwd); tag=$2; shift 2
here=$(cd "$(dirname "$0")" && pwd)
out=${CG_DIR:-${TMPDIR:-/tmp}/cg}
py=${PYTHON:-$here/../../.venv/bin/python}
mkdir -p "$out"
[ -f "$out/libcgctl.so" ] || gcc -O2 -shared -fPIC -o "$out/libcgctl.so" "$here/cgctl.c"
cd "$out"
PYTHONPATH=$tree/src "$py" "$here/case.py" - "$@" > /dev/null 2>&1
PYTHONPATH=$tree/src valgrind --tool=callgrind --instr-atstart=no --dump-instr=yes \
  --callgrind-out-file="$out/$tag.out" "$py" "$here/case.py" "$out/libcgctl.so" "$@" \
  > "$out/$tag.stdout" 2> "$out/$tag.stderr"
echo "$tag $(grep -h '^totals' "$out/$tag.out".* | tail -1) $(cat "$out/$tag.stdout")" \
  | tee -a "$out/exp.txt"

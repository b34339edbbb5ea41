#!/usr/bin/env bash
# The coupling measurements in one GPU call (after warp is staged, see GPU.md):
#   OUT=... bash benchmarks/gpu_issue4.sh
set -uo pipefail
export PYTHONPATH=$HOME/warp-site:$PWD PYTHONUNBUFFERED=1 WARP_CACHE_PATH=$HOME/wc
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
nvidia-smi --query-gpu=name --format=csv,noheader | tee "$OUT/gpu.txt"
run() { local name=$1 t=$2; shift 2; local t0=$(date +%s)
  timeout "$t" "$@" > "$OUT/$name.txt" 2>&1; echo "$name rc $? $(( $(date +%s) - t0 )) s"; tail -n 4 "$OUT/$name.txt"; }
run piping 150 python3 -m warpsph.cli piping --device cuda:0 --out "$OUT/piping" --t-end 2.0 --quiet
run upward 150 python3 benchmarks/upward_seepage.py --device cuda:0
run crit_loose 100 python3 -m warpsph.cli critical-head sheet-pile-loose --device cuda:0 --ramp-time 3 --frames 60
run crit_dense 100 python3 -m warpsph.cli critical-head sheet-pile-dense --device cuda:0 --ramp-time 3 --frames 60
run coupling 100 python3 benchmarks/coupling_validation.py --device cuda:0 --out "$OUT"
rm -f "$OUT"/piping/*/*.h5 "$OUT"/piping/*/*.xmf

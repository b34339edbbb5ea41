#!/usr/bin/env bash
# A short version of gpu_issue4.sh for a small GPU budget: piping (2 s) and upward seepage.
set -uo pipefail
export PYTHONPATH=$HOME/warp-site:$PWD PYTHONUNBUFFERED=1 WARP_CACHE_PATH=$HOME/wc
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
nvidia-smi --query-gpu=name --format=csv,noheader | tee "$OUT/gpu.txt"
t0=$(date +%s)
timeout 170 python3 -m warpsph.cli piping --device cuda:0 --out "$OUT/piping" --t-end 2.0 --quiet > "$OUT/piping.txt" 2>&1
echo "piping rc $? $(( $(date +%s) - t0 )) s"; cat "$OUT/piping.txt" | tail -n 6
t0=$(date +%s)
timeout 110 python3 benchmarks/upward_seepage.py --device cuda:0 > "$OUT/upward.txt" 2>&1
echo "upward rc $? $(( $(date +%s) - t0 )) s"; grep -v "^e " "$OUT/upward.txt" | tail -n 4
rm -f "$OUT"/piping/*/*.h5 "$OUT"/piping/*/*.xmf

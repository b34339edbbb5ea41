#!/usr/bin/env bash
# One GPU session after warp's two parts are staged (see ../shared/docs/GPU.md):
#   bash benchmarks/gpu_session.sh [tests|throughput|validation|coupling|throughput-coupled|throughput-all|throughput-3d|piping|critical ...]
# blockdim: the sheet-pile and water steps at 256 and 128 threads per block (--block-dim).
# throughput-3d: the 3-D water step at 1e6 and 1e7 particles and the 3-D sheet-pile tank (a pile of finite width)
# at >= 5M particles (issue 6's 3-D figures).
# throughput-all: every throughput case (water, soil, coupled, sheet-pile, sheet-pile-air) at ~1e6 particles,
# each compared with the last recorded figure of its card (benchmarks/regression.py; record them here after).
# Writes logs and JSON under $OUT.
set -uo pipefail
export PYTHONPATH=$HOME/warp-site:/tmp/site:$PWD
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}
mkdir -p "$OUT"
. "$(dirname "$0")/gpu_common.sh"  # pack_out on exit
if [ -d .whl ] && [ ! -d /tmp/site ]; then
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --target /tmp/site .whl/*.whl
fi
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
for what in ${@:-tests throughput validation}; do
  case $what in
    tests)
      WARPSPH_TEST_DEVICES=cuda:0 timeout 300 python3 -m pytest -q -k "cuda" -p no:cacheprovider tests 2>&1 \
        | tee "$OUT/pytest_cuda.log" | tail -15 ;;
    throughput)
      timeout ${THR_TIMEOUT:-300} python3 benchmarks/throughput.py --device cuda:0 --sizes ${THR_SIZES:-1e5 1e6 4e6} --json "$OUT/throughput.json" \
        2>"$OUT/throughput.err" | tee "$OUT/throughput.md" ;;
    validation)
      timeout ${VAL_TIMEOUT:-400} python3 benchmarks/validation.py --device cuda:0 --large --out "$OUT" --cases ${VAL_CASES:-still-water poiseuille hydrostatic dam-break} 2>"$OUT/validation.err" \
        | tee "$OUT/validation.md" ;;
    coupling)
      timeout ${CPL_TIMEOUT:-300} python3 benchmarks/coupling_validation.py --device cuda:0 --out "$OUT" \
        2>"$OUT/coupling.err" | tee "$OUT/coupling.md" ;;
    piping)
      timeout ${PIP_TIMEOUT:-300} python3 -m warpsph.cli piping --device cuda:0 --out "$OUT/piping" --quiet \
        2>"$OUT/piping.err" | tee "$OUT/piping.md" ;;
    critical)
      for s in sheet-pile-loose sheet-pile-dense; do
        timeout ${CRIT_TIMEOUT:-200} python3 -m warpsph.cli critical-head $s --device cuda:0 --ramp-time ${RAMP:-2} \
          --frames 40 2>"$OUT/critical_$s.err" | tee "$OUT/critical_$s.txt"
      done ;;
    throughput-coupled)
      timeout ${THR_TIMEOUT:-300} python3 benchmarks/throughput.py --case coupled --device cuda:0 --sizes ${THR_SIZES:-1e6} \
        --json "$OUT/throughput_coupled.json" 2>"$OUT/throughput_coupled.err" | tee "$OUT/throughput_coupled.md" ;;
    throughput-all)
      # most wanted first (issue 6: the full coupled step and the air scenes), so a short call keeps them
      t() { local tag=$1; shift; timeout ${THR_TIMEOUT:-200} python3 benchmarks/throughput.py "$@" --device cuda:0 \
              --sizes ${THR_SIZES:-1e6} --json "$OUT/throughput_$tag.json" 2>"$OUT/throughput_$tag.err" \
              | tee "$OUT/throughput_$tag.md"; }
      t sheet-pile --case sheet-pile
      t air_direct --case sheet-pile-air --direct  # three layers: never checked captured
      t water --case water
      t soil --case soil
      t coupled --case coupled
      t air --case sheet-pile-air ;;
    throughput-3d)
      for c in "water-3d 1e6 1e7" "sheet-pile-3d 3e5 5e6"; do
        set -- $c
        timeout ${THR_TIMEOUT:-280} python3 benchmarks/throughput.py --case $1 --device cuda:0 --sizes $2 $3 \
          --json "$OUT/throughput_$1.json" 2>"$OUT/throughput_$1.err" | tee "$OUT/throughput_$1.md"
      done ;;
    blockdim)
      # session 25's register counts (benchmarks/registers.py): water_momentum_soil 162, soil_momentum 255 per thread;
      # 128 threads per block keep 12 warps per SM resident at 162 against 8 at 256. Default, then 128, same call.
      for c in sheet-pile water; do
        for bd in 256 128; do
          timeout ${THR_TIMEOUT:-150} python3 benchmarks/throughput.py --case $c --device cuda:0 --sizes ${THR_SIZES:-1e6} \
            --block-dim $bd --json "$OUT/throughput_${c}_bd$bd.json" 2>"$OUT/throughput_${c}_bd$bd.err" \
            | tee "$OUT/throughput_${c}_bd$bd.md"
        done
      done ;;
  esac
done

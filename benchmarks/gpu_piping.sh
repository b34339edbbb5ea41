#!/usr/bin/env bash
# Sheet-pile piping on one GPU (after warp is staged, see ../shared/docs/GPU.md):
#   OUT=... bash benchmarks/gpu_piping.sh sweep     # ramps and constant-head runs side by side (JSON series)
#   OUT=... bash benchmarks/gpu_piping.sh fine        # loose/dense at 1.3e5 particles side by side (graph if it checks)
#   OUT=... bash benchmarks/gpu_piping.sh compare   # warpsph piping at 1e5 particles, alone on the card
#   OUT=... bash benchmarks/gpu_piping.sh converge  # graph probe, then holds at dx 2.5/1.25 mm and slow ramps, side by side
#   OUT=... bash benchmarks/gpu_piping.sh graph     # graph probe, then warpsph piping at 1.3e5 particles alone (time to answer)
#   OUT=... bash benchmarks/gpu_piping.sh ramps     # 0.04 and 0.02 m/s ramps at dx 5 / 2.5 mm for both sands, side by side
#   OUT=... bash benchmarks/gpu_piping.sh consistent # the 'consistent' pore-pressure gradient against 'difference':
#                                                   # critical heads by 0.02 m/s ramps, upward seepage at 4 and 8 s ramps
#   OUT=... bash benchmarks/gpu_piping.sh 3d        # sheet-pile-3d: the head field against the 3-D Laplace reference
#                                                   # (rigid, dx 5 and 2.5 mm), then the loose sand held at H = 0.22 m
#   OUT=... bash benchmarks/gpu_piping.sh air       # three phases: critical head with air by ramp against the saturated
#                                                   # sand, holds at 2.5 mm, air-escape at dx 5 / 2.5 mm, upward 2.5 mm
#   OUT=... bash benchmarks/gpu_piping.sh ensemble  # the dense 0.020 m/s ramp at dx 5 mm: one plain run, six jittered (1e-4 dx)
#   OUT=... bash benchmarks/gpu_piping.sh fine-ramps # both 0.020 m/s ramps at dx 1.25 mm, side by side, in parts
#                                                   # over several calls (checkpoints in $RAMPDIR; run it again)
set -uo pipefail
export PYTHONPATH=$HOME/warp-site:$PWD PYTHONUNBUFFERED=1 WARP_CACHE_PATH=$HOME/wc
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT/sweep"
. "$(dirname "$0")/gpu_common.sh"  # pack_out on exit
nvidia-smi --query-gpu=name --format=csv,noheader | tee "$OUT/gpu.txt"
T=${T:-540}
G=""  # extra piping_sweep options of a mode (--direct / --graph)
# one run in the background: s NAME ARGS... -> $OUT/sweep/NAME.json and .txt
s() { local name=$1; shift; timeout "$T" python3 benchmarks/piping_sweep.py "$@" $G --json "$OUT/sweep/$name.json" > "$OUT/sweep/$name.txt" 2>&1 & }
case ${1:-sweep} in
  sweep)
    # compile once before the side-by-side runs share the kernel cache
    python3 benchmarks/piping_sweep.py hold sheet-pile-loose --t-end 0.002 --frames 1 --json "$OUT/sweep/warm.json" > "$OUT/sweep/warm.txt" 2>&1
    for sc in loose dense; do
      if [ $sc = loose ]; then hr="--h-start 0.12 --h-end 0.28"; else hr="--h-start 0.14 --h-end 0.30"; fi
      s ramp4_5mm_$sc ramp sheet-pile-$sc --dx 0.005 --ramp-time 4 --frames 80 $hr
      s ramp2_5mm_$sc ramp sheet-pile-$sc --dx 0.005 --ramp-time 2 --frames 80 $hr
      s ramp3_2p5mm_$sc ramp sheet-pile-$sc --dx 0.0025 --ramp-time 3 --frames 60 $hr
      s hold_2p5mm_$sc hold sheet-pile-$sc --dx 0.0025 --t-end 3 --frames 30
      s hold_5mm_$sc hold sheet-pile-$sc --dx 0.005 --t-end 4 --frames 40
    done
    s hold_rigid_5mm_loose hold sheet-pile-loose --rigid --dx 0.005 --t-end 4 --frames 40
    wait
    for f in "$OUT"/sweep/*.txt; do echo "$(basename "$f"): $(tail -n 1 "$f")"; done
    # the device tool returns only a few files: pack the series into one
    tar czf "$OUT/sweep.tgz" -C "$OUT" sweep && rm -rf "$OUT/sweep" ;;
  fine)
    # the 1.3e5-particle loose/dense pair side by side (captured by default since the guarded capture
    # checked on an H100 in session 8; the probe first, for the record)
    timeout 200 python3 benchmarks/probe_graph.py 0.00125 > "$OUT/probe.txt" 2>&1
    cat "$OUT/probe.txt"
    for sc in loose dense; do
      timeout "$T" python3 benchmarks/piping_sweep.py hold sheet-pile-$sc --dx 0.00125 --t-end ${TEND:-2.0} \
        --frames 40 --json "$OUT/fine_$sc.json" > "$OUT/fine_$sc.txt" 2>&1 &
    done
    wait
    tail -n 2 "$OUT"/fine_*.txt
    tar czf "$OUT/fine.tgz" -C "$OUT" probe.txt fine_loose.json fine_dense.json fine_loose.txt fine_dense.txt ;;
  converge)
    # everything stops by END (seconds after the start; the device call's limit is 600 s)
    END=$(( $(date +%s) + ${BUDGET:-540} ))
    timeout 200 python3 benchmarks/probe_graph.py 0.00125 > "$OUT/probe.txt" 2>&1  # graph check, for the record
    cat "$OUT/probe.txt"
    left=$(( END - $(date +%s) - 15 ))
    if [ "$left" -lt 60 ]; then echo "converge: only ${left} s left after the probe; nothing run"; exit 1; fi
    K=${PERM:+--permeability $PERM}  # PERM=0.01: the soil's k [m/s] for every run (default: the scenes')
    s() { local name=$1; shift; timeout "$left" python3 benchmarks/piping_sweep.py "$@" $K --json "$OUT/sweep/$name.json" > "$OUT/sweep/$name.txt" 2>&1 & }
    for sc in loose dense; do
      if [ $sc = loose ]; then hr="--h-start 0.12 --h-end 0.28"; else hr="--h-start 0.14 --h-end 0.30"; fi
      s hold_1p25mm_$sc hold sheet-pile-$sc --dx 0.00125 --t-end 2 --frames 40
      s hold_2p5mm_$sc hold sheet-pile-$sc --dx 0.0025 --t-end 3 --frames 60
      s ramp8_5mm_$sc ramp sheet-pile-$sc --dx 0.005 --ramp-time 8 --frames 160 --stop 0.002 $hr
      s ramp8_2p5mm_$sc ramp sheet-pile-$sc --dx 0.0025 --ramp-time 8 --frames 160 --stop 0.002 $hr
    done
    for u in 0.005 0.0025; do  # upward seepage (VALIDATION case 9), e = 0.9 then 0.6
      timeout "$left" python3 benchmarks/upward_seepage.py --device cuda:0 --dx $u --ramp 4 --out "$OUT/sweep" > "$OUT/sweep/upward_$u.txt" 2>&1 &
    done
    wait
    for f in "$OUT"/sweep/*.txt; do echo "$(basename "$f"): $(tail -n 1 "$f")"; done
    cp "$OUT/probe.txt" "$OUT/sweep/"
    tar czf "$OUT/converge.tgz" -C "$OUT" sweep && rm -rf "$OUT/sweep" ;;
  graph)
    # the captured coupled step against direct launches (grid descriptors guarded), then the main job
    # alone on the card with the graph if the probe agrees (else direct)
    timeout 240 python3 benchmarks/probe_graph.py 0.00125 > "$OUT/probe.txt" 2>&1
    cat "$OUT/probe.txt"
    if ! grep -q CAPTURE_OK "$OUT/probe.txt"; then echo "graph: the probe failed; main job not run"; exit 1; fi
    t0=$(date +%s)
    timeout "$T" python3 -m warpsph.cli piping --device cuda:0 --dx ${DX:-0.00125} --t-end ${TEND:-1.0} \
      --out "$OUT/piping" --quiet --graph 2>&1 | tee "$OUT/piping.txt"
    echo "piping wall $(( $(date +%s) - t0 )) s"
    rm -f "$OUT"/piping/*/*.xmf "$OUT"/piping/*/*.ckpt.h5
    find "$OUT/piping" -name '*.h5' -size +40M -delete ;;
  ramps)
    # the CPU's ramp rate (0.04 m/s), the dense one carried past its CPU ramp end (0.30 m)
    G=${RAMPGRAPH:---direct}  # RAMPGRAPH=--graph once the probe has passed on this card
    python3 benchmarks/piping_sweep.py hold sheet-pile-loose --dx 0.005 --t-end 0.002 --frames 1 $G --json "$OUT/sweep/warm.json" > "$OUT/sweep/warm.txt" 2>&1
    s ramp_2p5mm_loose ramp sheet-pile-loose --dx 0.0025 --ramp-time 4 --frames 80 --h-start 0.12 --h-end 0.28
    s ramp_2p5mm_dense ramp sheet-pile-dense --dx 0.0025 --ramp-time 5.5 --frames 110 --h-start 0.14 --h-end 0.36
    s ramp_5mm_dense ramp sheet-pile-dense --dx 0.005 --ramp-time 5.5 --frames 110 --h-start 0.14 --h-end 0.36
    # half the rate (0.02 m/s) for the dense sand, from below its Terzaghi head (0.239 m), stopped past 1 mm
    s slow_2p5mm_dense ramp sheet-pile-dense --dx 0.0025 --ramp-time 6 --frames 120 --h-start 0.20 --h-end 0.32 --stop 0.001
    s slow_5mm_dense ramp sheet-pile-dense --dx 0.005 --ramp-time 6 --frames 120 --h-start 0.20 --h-end 0.32 --stop 0.001
    s slow_2p5mm_loose ramp sheet-pile-loose --dx 0.0025 --ramp-time 6 --frames 120 --h-start 0.16 --h-end 0.28 --stop 0.001
    # upward seepage (case 9) at dx 2.5 mm, both void ratios (the thick sheet's tip no longer draws water in)
    timeout "$T" python3 benchmarks/upward_seepage.py --device cuda:0 --dx 0.0025 --ramp 4 --out "$OUT/sweep" \
      > "$OUT/sweep/upward_2p5mm.txt" 2>&1 &
    # the Hysing et al. (2009) rising bubble at R/dx = 20, 40 (issue 5)
    timeout "$T" python3 benchmarks/rising_bubble.py --device cuda:0 --dx 0.0125 0.00625 --json "$OUT/sweep/bubble.json" \
      > "$OUT/sweep/bubble.txt" 2>&1 &
    wait
    for f in "$OUT"/sweep/*.txt; do echo "$(basename "$f"): $(tail -n 1 "$f")"; done
    tar czf "$OUT/ramps.tgz" -C "$OUT" sweep && rm -rf "$OUT/sweep" ;;
  consistent)
    G=${RAMPGRAPH:---direct}
    python3 benchmarks/piping_sweep.py hold sheet-pile-loose --dx 0.005 --t-end 0.002 --frames 1 $G --json "$OUT/sweep/warm.json" > "$OUT/sweep/warm.txt" 2>&1
    for g in consistent difference; do  # session 8's 0.020 m/s ramps (CPU: both +7.7 % with difference)
      s slow_5mm_dense_$g ramp sheet-pile-dense --dx 0.005 --ramp-time 4 --frames 80 --h-start 0.22 --h-end 0.30 --stop 0.001 --gradient $g
      s slow_5mm_loose_$g ramp sheet-pile-loose --dx 0.005 --ramp-time 3 --frames 60 --h-start 0.19 --h-end 0.25 --stop 0.001 --gradient $g
      s slow_2p5mm_dense_$g ramp sheet-pile-dense --dx 0.0025 --ramp-time 4 --frames 80 --h-start 0.22 --h-end 0.30 --stop 0.001 --gradient $g
      s slow_2p5mm_loose_$g ramp sheet-pile-loose --dx 0.0025 --ramp-time 3 --frames 60 --h-start 0.19 --h-end 0.25 --stop 0.001 --gradient $g
    done
    for r in 4 8; do for u in 0.005 0.0025; do
      timeout "$T" python3 benchmarks/upward_seepage.py --device cuda:0 --dx $u --ramp $r --frames $(( r * 10 )) \
        --gradient consistent --out "$OUT/sweep/up_${r}_$u" > "$OUT/sweep/upward_${r}_$u.txt" 2>&1 &
    done; done
    wait
    for f in "$OUT"/sweep/*.txt; do echo "$(basename "$f"): $(tail -n 1 "$f")"; done
    tar czf "$OUT/consistent.tgz" -C "$OUT" sweep && rm -rf "$OUT/sweep" ;;
  3d)
    # one run at a time (the 2.5 mm tank is 2.6M particles); each writes its JSON after every frame
    timeout 150 python3 benchmarks/sheet_pile_3d.py --device cuda:0 --dx 0.005 --rigid --t-end 0.4 --frames 8 \
      --json "$OUT/sp3d_rigid_5mm.json" 2>&1 | tail -n 3
    timeout 200 python3 benchmarks/sheet_pile_3d.py --device cuda:0 --dx 0.005 --t-end 1.0 --frames 20 \
      --json "$OUT/sp3d_hold_5mm.json" 2>&1 | tail -n 3
    timeout $(( T - 360 > 60 ? T - 360 : 60 )) python3 benchmarks/sheet_pile_3d.py --device cuda:0 --dx 0.0025 --rigid \
      --t-end 0.4 --frames 8 --json "$OUT/sp3d_rigid_2p5mm.json" 2>&1 | tail -n 3 ;;
  air)
    # three layers were never checked captured on a GPU: direct launches unless RAMPGRAPH=--graph
    G=${RAMPGRAPH:---direct}
    python3 benchmarks/piping_sweep.py hold sheet-pile-air --dx 0.005 --t-end 0.002 --frames 1 $G --json "$OUT/sweep/warm.json" > "$OUT/sweep/warm.txt" 2>&1
    # the critical head with air by a ramp at 0.02 m/s from well below the saturated Terzaghi head (0.2016 m),
    # beside the saturated sand at the same rate and the same numerics (no pore-water shifting: it is off
    # by default where air shares the pores); stopped past 1 mm of prism heave
    s ramp_5mm_air ramp sheet-pile-air --dx 0.005 --ramp-time 8 --frames 160 --h-start 0.10 --h-end 0.26 --stop 0.001
    s ramp_5mm_loose ramp sheet-pile-loose --dx 0.005 --ramp-time 8 --frames 160 --h-start 0.10 --h-end 0.26 --stop 0.001 --pore-shifting 0
    s ramp_2p5mm_air ramp sheet-pile-air --dx 0.0025 --ramp-time 8 --frames 160 --h-start 0.10 --h-end 0.26 --stop 0.001
    s hold_2p5mm_air hold sheet-pile-air --dx 0.0025 --t-end 1 --frames 20
    s hold_2p5mm_loose hold sheet-pile-loose --dx 0.0025 --t-end 1 --frames 20 --pore-shifting 0
    timeout "$T" python3 benchmarks/air_escape.py --device cuda:0 --dx 0.005 0.0025 --t-end 0.6 \
      --json "$OUT/sweep/air_escape.json" > "$OUT/sweep/air_escape.txt" 2>&1 &
    timeout "$T" python3 benchmarks/upward_seepage.py --device cuda:0 --dx 0.0025 --ramp 4 --out "$OUT/sweep" \
      > "$OUT/sweep/upward_2p5mm.txt" 2>&1 &
    wait
    for f in "$OUT"/sweep/*.txt; do echo "$(basename "$f"): $(tail -n 1 "$f")"; done
    tar czf "$OUT/air.tgz" -C "$OUT" sweep && rm -rf "$OUT/sweep" ;;
  compare)
    t0=$(date +%s)
    timeout "$T" python3 -m warpsph.cli piping --device cuda:0 --dx ${DX:-0.00125} --t-end ${TEND:-2.0} \
      --out "$OUT/piping" --quiet ${GRAPH:-} 2>&1 | tee "$OUT/piping.txt"
    echo "piping wall $(( $(date +%s) - t0 )) s"
    rm -f "$OUT"/piping/*/*.xmf "$OUT"/piping/*/*.ckpt.h5
    find "$OUT/piping" -name '*.h5' -size +40M -delete ;;
  ensemble)
    # the dense onset's spread (session 24: +10.7 / +13.8 / > +12.5 % from rounding-level changes): the 0.020 m/s ramp
    # at dx 5 mm unjittered and six members whose soil starts moved by 1e-4 dx (Simulation.jitter, seeds 1-6), side by
    # side; read each with piping.heave_onset_reading afterwards. G=--graph with warp >= 1.20 (checked in session 8)
    G=${RAMPGRAPH:-}
    python3 benchmarks/piping_sweep.py hold sheet-pile-dense --t-end 0.002 --frames 1 $G --json "$OUT/sweep/warm.json" > "$OUT/sweep/warm.txt" 2>&1
    r="ramp sheet-pile-dense --dx 0.005 --ramp-time 4 --h-start 0.22 --h-end 0.30 --frames 80 --stop 0.0006"
    s dense_j0 $r
    for seed in 1 2 3 4 5 6; do s dense_j$seed $r --jitter 1e-4 --seed $seed; done
    wait
    for f in "$OUT"/sweep/*.txt; do echo "$(basename "$f"): $(tail -n 1 "$f")"; done
    tar czf "$OUT/ensemble.tgz" -C "$OUT" sweep && rm -rf "$OUT/sweep" ;;
  fine-ramps)
    # the critical heads by the 0.020 m/s ramps at dx 1.25 mm (1.3e5 particles; session 25 had them at 2.5 mm:
    # loose -0.95 %, dense +9.2 %). The dense ramp is ~650 s of the card, more than a call: each run writes a
    # checkpoint after every frame in $RAMPDIR (kept while the machine stays warm), stops after WALL seconds, and
    # the next call with this mode goes on from it (piping_sweep --resume). Repeat until both say they stopped.
    G=${RAMPGRAPH---graph}; R=${RAMPDIR:-$HOME/ramps}; mkdir -p "$R"  # RAMPGRAPH= (empty): default launches
    if ! ls "$R"/*.json > /dev/null 2>&1; then
      python3 benchmarks/piping_sweep.py hold sheet-pile-loose --dx 0.00125 --t-end 0.0005 --frames 1 $G --json "$R/warm.json" > "$R/warm.txt" 2>&1
      rm -f "$R/warm.json"
    fi
    r() { local name=$1; shift; local more=""; [ -f "$R/$name.json" ] && more=--resume
          timeout "$T" python3 benchmarks/piping_sweep.py "$@" $G --json "$R/$name.json" --checkpoint \
            --wall-limit "${WALL:-470}" $more >> "$R/$name.txt" 2>&1 & }
    r ramp_1p25mm_loose ramp sheet-pile-loose --dx 0.00125 --ramp-time 3 --h-start 0.19 --h-end 0.25 --frames 60 --stop 0.0006
    r ramp_1p25mm_dense ramp sheet-pile-dense --dx 0.00125 --ramp-time 4 --h-start 0.22 --h-end 0.30 --frames 80 --stop 0.0006
    wait
    cp "$R"/*.json "$R"/*.txt "$OUT/sweep/"
    for f in "$OUT"/sweep/*.txt; do echo "$(basename "$f"): $(tail -n 1 "$f")"; done
    tar czf "$OUT/fine_ramps.tgz" -C "$OUT" sweep && rm -rf "$OUT/sweep" ;;
esac

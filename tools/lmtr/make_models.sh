#!/usr/bin/env bash
# How models/lmtr_flat_v1.lmtr, lmtr_flat_v2.lmtr, lmtr_flat_v3.lmtr and lmtr_terrain_v1.lmtr were made (and the Fig. 7 figures
# in models/README.md). About two hours on 2 busy cores; set WORK to keep the data elsewhere.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${STRIDE_BUILD_DIR:-$root/build}"
work="${WORK:-$root/build/lmtr_work}"
mkdir -p "$work"
gen="$build/bin/stride_lmtr_gen"
train="/usr/bin/python3 $root/tools/lmtr/train_cvae.py"
# One Fig. 7 block of held-out tasks: fig7_block MODEL FIRST_TASK OUT_JSON [more bench options].
fig7_block() {
  local model="$1" first="$2" out="$3"
  shift 3
  "$build/bin/stride_lmtr_bench" --model "$model" --first-task "$first" --tasks 240 --cycles 3 --max-iter 60 \
    --exact-hessian --warm-start-mu 1e-4 --c2 --force-fit --force-ridge 1 --fresh-kkt-analysis \
    --decoder-runs 10 --json "$@" --out-json "$out"
}

"$gen" --kind flat --out "$work/flat_s3" --tasks 200 --of 8 --jobs 2 --seed 3
$train --dataset "$work/flat_s3" --out "$root/models/lmtr_flat_v1.lmtr" \
  --epochs 300 --hidden 256,256 --batch 64 --lr 1e-3 --beta 0.2 --eval-every 50 --threads 2 --quiet --std-floor 0

# v2 (session 14): the same expert settings, 8x the tasks (two seeds), the default --std-floor;
# about 10 min of generation and 28 min of training on 2 cores. The runtime's flat model since session 15.
"$gen" --kind flat --out "$work/flat_s5_big" --tasks 1600 --of 16 --jobs 2 --seed 5
"$gen" --kind flat --out "$work/flat_s7_big" --tasks 1600 --of 16 --jobs 2 --seed 7
$train --dataset "$work/flat_s5_big" "$work/flat_s7_big" --out "$root/models/lmtr_flat_v2.lmtr" \
  --epochs 300 --hidden 256,256 --batch 64 --lr 1e-3 --beta 0.2 --eval-every 50 --threads 1 --quiet --max-pairs 12000

"$gen" --kind terrain --out "$work/terrain_s1" --tasks 30 --segments 3 --of 6 --jobs 2 --seed 1
$train --dataset "$work/terrain_s1" --out "$root/models/lmtr_terrain_v1.lmtr" \
  --epochs 300 --hidden 128,128 --batch 32 --lr 1e-3 --beta 0.05 --eval-every 50 --quiet --std-floor 0

# Held-out tasks (seed 1000, not used in training): 240 tasks x 3 cycles, 9-13 min each.
"$build/bin/stride_lmtr_bench" --model "$root/models/lmtr_flat_v2.lmtr" --tasks 240 --cycles 3 --max-iter 60 \
  --exact-hessian --warm-start-mu 1e-4 --c2 --force-fit --force-ridge 1 --fresh-kkt-analysis --decoder-runs 2000 \
  --out-json "$root/models/lmtr_flat_v2.fig7.json" --png "$root/models/lmtr_flat_v2.fig7.png"
# The next 240 held-out tasks (session 14's check), both models.
for m in v1 v2; do
  fig7_block "$root/models/lmtr_flat_$m.lmtr" 240 "$root/models/lmtr_flat_$m.fig7_tasks240.json"
done
# Tasks 480-719 (session 15), both models, also with the exact Hessian damped by 0.01 I.
for m in v1 v2; do
  fig7_block "$root/models/lmtr_flat_$m.lmtr" 480 "$root/models/lmtr_flat_$m.fig7_tasks480.json"
  fig7_block "$root/models/lmtr_flat_$m.lmtr" 480 "$root/models/lmtr_flat_$m.fig7_tasks480_damped.json" --hessian-damping 0.01
done
# Tasks 720-959 and 960-1199 (session 15), the runtime's v2: with the three blocks above, 3600 cycles.
for first in 720 960; do
  fig7_block "$root/models/lmtr_flat_v2.lmtr" $first "$root/models/lmtr_flat_v2.fig7_tasks$first.json"
done
"$build/bin/stride_lmtr_bench" --model "$root/models/lmtr_flat_v1.lmtr" --tasks 240 --cycles 3 --max-iter 60 \
  --exact-hessian --warm-start-mu 1e-4 --c2 --force-fit --force-ridge 1 --fresh-kkt-analysis \
  --out-json "$root/models/lmtr_flat_v1.fig7.json" --png "$root/models/lmtr_flat_v1.fig7.png"
# The same with Ipopt's Hessian regularization decaying slowly for both guesses and LMTR's
# nearly active bounds snapped (session 11, models/README.md).
"$build/bin/stride_lmtr_bench" --model "$root/models/lmtr_flat_v1.lmtr" --tasks 240 --cycles 3 --max-iter 60 \
  --exact-hessian --warm-start-mu 1e-4 --c2 --force-fit --force-ridge 1 --snap-bounds 0.02 --ipopt perturb_dec_fact=0.9 --fresh-kkt-analysis \
  --out-json "$root/models/lmtr_flat_v1.fig7_pdf0.9.json" --png "$root/models/lmtr_flat_v1.fig7_pdf0.9.png"

# Faster expert data for the MPC (0.2 s replanning, 0.25-0.85 m/s; generation resumes when re-run):
#   "$gen" --kind flat --out "$work/flat_v3" --tasks 600 --of 12 --jobs 2 --seed 11 --segments 10 \
#     --replan-period 0.2 --speed-min 0.25 --speed-max 0.85 --lateral-max 0.15 --yaw-max-deg 15
#   /usr/bin/python3 "$root/tools/lmtr/lmtr_dataset.py" "$work/flat_v3_sub" --subset-of "$work/flat_v3"
# (a model on it plus flat_s3 did not beat lmtr_flat_v1 in Fig. 7; see models/README.md)
# v3 (session 16): v2's seed-5 tasks with the experts solved by the exact Hessian, as the Fig. 7
# refinement is; 18 min of generation (1569 of 1600 tasks kept), 13 min of training on 2 threads.
"$gen" --kind flat --out "$work/flat_s5_exact" --tasks 1600 --of 16 --jobs 2 --seed 5 --hessian exact
$train --dataset "$work/flat_s5_exact" --out "$root/models/lmtr_flat_v3.lmtr" \
  --epochs 300 --hidden 256,256 --batch 64 --lr 1e-3 --beta 0.2 --eval-every 50 --threads 2 --quiet --max-pairs 12000
# Held-out blocks (session 16): v3 on tasks 0-479 and 1200-1679, v2 on 1200-1679 (7-9 min each, two at a time).
for first in 0 240 1200 1440; do
  fig7_block "$root/models/lmtr_flat_v3.lmtr" $first "$root/models/lmtr_flat_v3.fig7_tasks$first.json"
done
for first in 1200 1440; do
  fig7_block "$root/models/lmtr_flat_v2.lmtr" $first "$root/models/lmtr_flat_v2.fig7_tasks$first.json"
done
/usr/bin/python3 "$root/tools/lmtr/plot_fig7.py" "$root/models/lmtr_flat_v3.fig7_tasks0.json" "$root/models/lmtr_flat_v3.fig7.png"
# The blocks pooled: JSON, and a PNG of the runs at the threshold by each iteration and the blocks' ratios.
/usr/bin/python3 "$root/tools/lmtr/pool_fig7.py" "$root"/models/lmtr_flat_v2.fig7.json \
  "$root"/models/lmtr_flat_v2.fig7_tasks{240,480,720,960,1200,1440}.json --png "$root/models/lmtr_flat_v2.fig7_pooled.png" \
  > "$root/models/lmtr_flat_v2.fig7_pooled.json"
/usr/bin/python3 "$root/tools/lmtr/pool_fig7.py" "$root"/models/lmtr_flat_v3.fig7_tasks{0,240,1200,1440}.json \
  --png "$root/models/lmtr_flat_v3.fig7_pooled.png" > "$root/models/lmtr_flat_v3.fig7_pooled.json"

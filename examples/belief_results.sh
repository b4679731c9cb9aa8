#!/bin/bash
# The belief comparisons of docs/results/2026-12-13-belief-*.md, end to end, into OUT (default
# runs/belief_results). About 20 min on 2 cores. Run from the repository root with the venv on.
# The quadruped uses policies/scripted/gait_table.json (examples/quadruped_gait_search.py).
set -euo pipefail
OUT=${1:-runs/belief_results}
mkdir -p "$OUT"
P='{"hidden_sizes": [10, 20, 40], "restarts": 2, "max_epochs": 100}'
# rover: data, 0.5 s sarcevic2023 classifier, compare (6 m and 12 m stripes)
terrain-env collect --robot rover --layout sarcevic2023 --speeds 0.6,1.0,1.4,1.8 --runs 3 \
    --seconds 40 --seed 0 --out "$OUT/rover_train.h5"
terrain-env train --method sarcevic2023 --dataset "$OUT/rover_train.h5" --window-s 0.5 \
    --params "$P" --out "$OUT/rover_sarcevic_w0.5.safetensors"
for L in 6 12; do
  terrain-env compare --robot rover --controller scripted \
      --belief "none,classifier:$OUT/rover_sarcevic_w0.5.safetensors,oracle" \
      --layouts sarcevic2023 --seeds 20 --workers 2 --stripe-length $L --out "$OUT/rover_${L}m"
done
# quadruped: data, 1.0 s sarcevic2023 classifier and paper 002's fusion2025 (small heatmap
# backbone), compare on 160 seeds each
terrain-env collect --robot quadruped --layout fusion2025 --speeds 0.4,0.7,1.0 --runs 4 \
    --seconds 30 --seed 0 --out "$OUT/quad_train.h5"
terrain-env train --method sarcevic2023 --dataset "$OUT/quad_train.h5" --window-s 1.0 \
    --params "$P" --out "$OUT/quad_sarcevic_w1.0.safetensors"
terrain-env compare --robot quadruped --controller scripted \
    --belief "none,classifier:$OUT/quad_sarcevic_w1.0.safetensors,oracle" \
    --layouts fusion2025 --seeds 160 --workers 2 --out "$OUT/quad_sarcevic"
terrain-env train --method fusion2025 --dataset "$OUT/quad_train.h5" --window-s 0.5 --hop-s 0.1 \
    --rate-hz 50 --params '{"heatmap_backbone": "small", "lr": 0.001, "epochs": 6, "n_threads": 1}' \
    --seed 0 --out "$OUT/quad_fusion.safetensors"
terrain-env compare --robot quadruped --controller scripted \
    --belief "none,classifier:$OUT/quad_fusion.safetensors,oracle" \
    --layouts fusion2025 --seeds 160 --workers 2 --out "$OUT/quad_fusion"

#!/bin/bash
# The benchmark of docs/results/2026-12-22-benchmark.md, end to end, into OUT (default
# runs/benchmark): a classifier per robot trained on training seeds (the rover: sarcevic2023 on
# the six sarcevic2023 materials; the quadruped: paper 002's multi-label fusion2025, which
# covers every layout), then the standard layout suite for each robot with every controller
# tuned alike (constant, reactive, scheduler with the oracle and with the classifier where it
# knows the layout's materials), evaluated on report seeds (--final). The suite's budget per
# (controller, belief) pair and layout: 16 Optuna trials x 2 training seeds, the best trial and
# the blind one re-scored on 6 more (the guard), 20 held-out episodes. About 1.5 hours on 2
# cores, the two robots side by side. Run from the repository root with the venv on.
set -euo pipefail
OUT=${1:-runs/benchmark}
mkdir -p "$OUT"
P='{"hidden_sizes": [10, 20, 40], "restarts": 2, "max_epochs": 100}'
if [ ! -f "$OUT/rover_sarcevic.safetensors" ]; then
  terrain-env collect --robot rover --layout sarcevic2023 --speeds 0.6,1.0,1.4,1.8 --runs 3 \
      --seconds 40 --seed 0 --out "$OUT/rover_train.h5"
  terrain-env train --method sarcevic2023 --dataset "$OUT/rover_train.h5" --window-s 0.5 \
      --params "$P" --out "$OUT/rover_sarcevic.safetensors"
fi
if [ ! -f "$OUT/quad_fusion.safetensors" ]; then
  terrain-env collect --robot quadruped --layout fusion2025 --speeds 0.4,0.7,1.0 --runs 4 \
      --seconds 30 --seed 0 --out "$OUT/quad_train.h5"
  terrain-env train --method fusion2025 --dataset "$OUT/quad_train.h5" --window-s 0.5 \
      --hop-s 0.1 --rate-hz 50 --seed 0 \
      --params '{"heatmap_backbone": "small", "lr": 0.001, "epochs": 6, "n_threads": 1}' \
      --out "$OUT/quad_fusion.safetensors"
fi
# the two robots side by side: the rover on two worker processes, the quadruped on one
terrain-env benchmark --robot rover --suite standard --final --workers 2 \
    --classifiers "sarcevic2023=$OUT/rover_sarcevic.safetensors" --out "$OUT/rover" &
terrain-env benchmark --robot quadruped --suite standard --final --workers 1 \
    --classifiers "fusion2025=$OUT/quad_fusion.safetensors" --out "$OUT/quadruped" &
wait

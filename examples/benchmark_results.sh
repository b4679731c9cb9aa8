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
# The envs draw run-to-run variability by default (material_variation=1.0); the page was
# measured without it, docs/results/2026-12-22-variation-reruns.md with it.
set -euo pipefail
OUT=${1:-runs/benchmark}
mkdir -p "$OUT"
bash "$(dirname "$0")/benchmark_classifiers.sh" "$OUT" both
# the two robots side by side: the rover on two worker processes, the quadruped on one
terrain-env benchmark --robot rover --suite standard --final --workers 2 \
    --classifiers "sarcevic2023=$OUT/rover_sarcevic.safetensors" --out "$OUT/rover" &
terrain-env benchmark --robot quadruped --suite standard --final --workers 1 \
    --classifiers "fusion2025=$OUT/quad_fusion.safetensors" --out "$OUT/quadruped" &
wait

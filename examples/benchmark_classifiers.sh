#!/bin/bash
# The classifiers that examples/benchmark_results.sh and examples/rl_seeds.sh drive with, into
# OUT (default runs/benchmark), each trained on training seeds only and kept when already there:
# the rover's sarcevic2023 MLP (0.5 s windows) on the six sarcevic2023 materials
# (OUT/rover_sarcevic.safetensors), and the quadruped's multi-label fusion2025 network
# (OUT/quad_fusion.safetensors). WHICH is rover, quadruped or both (default). A few minutes
# each on 2 cores. Run from the repository root with the venv on.
set -euo pipefail
OUT=${1:-runs/benchmark}
WHICH=${2:-both}
case "$WHICH" in rover|quadruped|both) ;; *)
  echo "benchmark_classifiers: WHICH must be rover, quadruped or both, got '$WHICH'" >&2
  exit 2 ;;
esac
mkdir -p "$OUT"
P='{"hidden_sizes": [10, 20, 40], "restarts": 2, "max_epochs": 100}'
if [ "$WHICH" != quadruped ] && [ ! -f "$OUT/rover_sarcevic.safetensors" ]; then
  terrain-env collect --robot rover --layout sarcevic2023 --speeds 0.6,1.0,1.4,1.8 --runs 3 \
      --seconds 40 --seed 0 --out "$OUT/rover_train.h5"
  terrain-env train --method sarcevic2023 --dataset "$OUT/rover_train.h5" --window-s 0.5 \
      --params "$P" --out "$OUT/rover_sarcevic.safetensors"
fi
if [ "$WHICH" != rover ] && [ ! -f "$OUT/quad_fusion.safetensors" ]; then
  terrain-env collect --robot quadruped --layout fusion2025 --speeds 0.4,0.7,1.0 --runs 4 \
      --seconds 30 --seed 0 --out "$OUT/quad_train.h5"
  terrain-env train --method fusion2025 --dataset "$OUT/quad_train.h5" --window-s 0.5 \
      --hop-s 0.1 --rate-hz 50 --seed 0 \
      --params '{"heatmap_backbone": "small", "lr": 0.001, "epochs": 6, "n_threads": 1}' \
      --out "$OUT/quad_fusion.safetensors"
fi

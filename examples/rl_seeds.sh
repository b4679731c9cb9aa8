#!/bin/bash
# Blind vs oracle vs classifier PPO agents over training seeds 0-4 on sarcevic2023 (shuffled
# stripes) and mixed (a random grid per seed), the hyper-parameters of
# docs/results/2026-12-13-rl-rover.md (100k decisions, action_mode speed, frame_skip 24, 4 envs),
# 20 evaluation episodes per agent on report seeds 20000-20019, aggregated into
# OUT/rl_summary.md and OUT/rl_summary.csv. 30 agents (three trained side by side per layout
# and seed) and 700 evaluation episodes: about 2 hours on 2 cores
# (docs/results/2026-12-22-rl-seeds.md); an interrupted run resumes (finished folders are kept). CLF is the rover classifier of the benchmark suite (trained by
# examples/benchmark_classifiers.sh when missing); on mixed it knows 6 of the 13 materials, so
# the oracle agent is deployed with its belief on sarcevic2023 only.
# Run from the repository root with the venv on. The default OUT lies in the repository and
# .gitignore tracks only each finished folder's config.json, episodes.csv and rl_compare.md:
# commit them after a stop and the job resumes elsewhere (the aggregate reads only those), so
# the run can be spread over several machines or days.
set -euo pipefail
OUT=${1:-docs/results/data/rl_seeds}
CLF=${2:-runs/benchmark/rover_sarcevic.safetensors}
if [ "$CLF" = runs/benchmark/rover_sarcevic.safetensors ]; then
  bash "$(dirname "$0")/benchmark_classifiers.sh" runs/benchmark rover
fi
export OMP_NUM_THREADS=1
python examples/rl_seeds.py --seeds 0,1,2,3,4 --layouts sarcevic2023,mixed --steps 100000 \
    --eval-seeds 20 --eval-seed-offset 20000 --classifier "$CLF" --workers 3 --out "$OUT"

#!/bin/bash
# The RL tables of docs/results/2026-12-13-rl-rover.md, into OUT (default runs/rl_results): PPO and
# SAC agents that set the rover's speed (action_mode=speed, the lane assist steers), blind vs
# oracle belief, the same budget per pair, 20 held-out episodes each, then every
# oracle-trained agent deployed with the sarcevic2023 classifier's belief. About 2.5 hours on 2
# cores. Run from the repository root with the venv on; CLF is a classifier trained as in
# examples/belief_results.sh (its rover_sarcevic_w0.5.safetensors).
set -euo pipefail
OUT=${1:-runs/rl_results}
CLF=${2:-runs/belief_results/rover_sarcevic_w0.5.safetensors}
export OMP_NUM_THREADS=1
for S in 0 1 2 3 4 5 6 7 8 9; do  # PPO: 100k decisions at 16.7 Hz = 6000 s of driving per agent
  python examples/rl_compare.py --steps 100000 --seed $S --workers 2 --action-mode speed \
      --frame-skip 24 --out "$OUT/ppo_s$S"
done
for S in 0 1 2 3 4; do  # SAC: 150k decisions at 25 Hz = 6000 s per agent
  python examples/rl_compare.py --algo sac --steps 150000 --seed $S --workers 2 \
      --action-mode speed --frame-skip 16 --out "$OUT/sac_s$S"
done
for A in ppo_s{0..9} sac_s{0..4}; do
  terrain-env compare --robot rover --controller "$OUT/$A/oracle/model.zip" \
      --belief "classifier:$CLF" --layouts sarcevic2023 --seeds 20 --workers 2 --no-plots \
      --out "$OUT/deploy_$A"
done

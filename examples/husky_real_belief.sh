#!/bin/bash
# Classifiers trained on real BorealTC recordings drive a simulated Husky A200: does a belief
# learned on real ground close any of the blind-to-oracle gap in simulation? ROOT is the
# BorealTC folder (its class folders of gzipped CSVs), OUT the output (default
# runs/husky_real_belief). Steps:
#  1. `terrain-env sim2real` trains svm-fft and rf-tdf on the real calibration half (BorealTC's
#     IMU, 1.7 s windows at 100 Hz) and saves each with its class map (ASPHALT -> asphalt,
#     FLOORING -> flooring, ICE -> ice, SANDY_LOAM -> sandy_loam, SNOW -> deep_snow); its
#     short simulated drives only give the transfer table, not the models;
#  2. `terrain-env compare` on the Husky (--env-kwargs), 6 m stripes of the five mapped
#     materials shuffled per seed: the tuned constant and reactive controllers (blind), the
#     tuned scheduler with each real-trained classifier's belief (resampled from the 400 Hz
#     stream to 100 Hz by the wrapper) and with the oracle, each tuned alike (16 trials x 2
#     training seeds, the guard on 6 more), 20 paired episodes on report seeds 20000+.
# About 15 min on 2 cores. Run from the repository root with the venv on; results:
# docs/results/2026-12-25-husky-real-belief.md.
set -euo pipefail
ROOT=${1:?usage: husky_real_belief.sh BOREALTC_ROOT [OUT]}
OUT=${2:-runs/husky_real_belief}
mkdir -p "$OUT"
if [ ! -f "$OUT/sim2real/real_rf-tdf.safetensors" ]; then
  terrain-env sim2real --robot husky --dataset borealtc --root "$ROOT" \
      --methods svm-fft,rf-tdf --seconds 6 --speeds 2 --runs-per-speed 1 \
      --out "$OUT/sim2real"
fi
LAYOUT='{"kind": "stripes", "materials": ["asphalt", "flooring", "ice", "sandy_loam", "deep_snow"], "length_m": 6.0, "shuffle": true}'
terrain-env compare --robot rover --env-kwargs '{"robot": "husky"}' \
    --controller constant,reactive,scheduler \
    --belief "none,oracle,classifier:svm-fft=$OUT/sim2real/real_svm-fft.safetensors,classifier:rf-tdf=$OUT/sim2real/real_rf-tdf.safetensors" \
    --layouts "$LAYOUT" --tune-trials 16 --tune-seeds 2 --tune-recheck 6 --final --seeds 20 \
    --workers 1 --no-plots --out "$OUT/compare"

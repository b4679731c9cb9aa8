"""How fast each rover controller drives on each material: does a "blind" agent adapt anyway?

Runs held-out episodes (seeds 10_000+, shuffled stripes, as ``terrain-env compare``) for each
``LABEL=CONTROLLER:BELIEF`` given (CONTROLLER: ``scripted`` or a saved SB3 model; BELIEF: a
``compare`` belief mode) and prints the mean forward speed of the body (m/s) per true
material under the robot, as a Markdown table. A blind scripted controller drives one
speed everywhere by construction; a blind RL agent sees its own vibration, torque and attitude
statistics in the observation, so it can slow down on rough ground without any belief.

    python examples/speed_by_material.py --seeds 5 \
        scripted-blind=scripted:none scripted-oracle=scripted:oracle \
        ppo-blind=runs/rl_compare/blind/model.zip:none \
        ppo-oracle=runs/rl_compare/oracle/model.zip:oracle
"""

from __future__ import annotations

import argparse
from collections import defaultdict

import numpy as np

from terrain_env.experiments.compare import held_out_layout, parse_beliefs, run_episode


def speeds(controller: str, belief: str, layout: dict, seeds: list[int]) -> dict[str, float]:
    """Mean forward speed (m/s) per true material over the episodes ``seeds``."""
    mode = parse_beliefs(belief)[0]
    per: dict[str, list[float]] = defaultdict(list)
    for seed in seeds:
        trace = run_episode("rover", "held_out", layout, mode, controller, seed, {},
                            record=True)["_trace"]
        for m, v in zip(trace["true"], trace["speed"], strict=True):
            if m is not None:
                per[m].append(v)
    return {m: float(np.mean(v)) for m, v in sorted(per.items())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("agents", nargs="+", metavar="LABEL=CONTROLLER:BELIEF")
    ap.add_argument("--layout", default="sarcevic2023")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--seed-offset", type=int, default=10_000)
    args = ap.parse_args()
    layout = held_out_layout(args.layout)
    seeds = list(range(args.seed_offset, args.seed_offset + args.seeds))
    rows = {}
    for spec in args.agents:
        label, sep, rest = spec.partition("=")
        controller, sep2, belief = rest.rpartition(":")
        if not (sep and sep2 and label and controller):
            raise SystemExit(f"agent {spec!r}: expected LABEL=CONTROLLER:BELIEF, e.g. "
                             f"ppo=runs/x/model.zip:oracle")
        rows[label] = speeds(controller, belief, layout, seeds)
    materials = sorted({m for r in rows.values() for m in r})
    print(f"mean speed (m/s) per material, {args.layout}, {args.seeds} held-out episodes "
          f"(seeds {seeds[0]}..{seeds[-1]})\n")
    print("| agent | " + " | ".join(materials) + " | max / min |")
    print("| --- " * (len(materials) + 2) + "|")
    for label, r in rows.items():
        v = [r.get(m, float("nan")) for m in materials]
        print(f"| {label} | " + " | ".join(f"{x:.2f}" for x in v)
              + f" | {np.nanmax(v) / max(np.nanmin(v), 1e-9):.1f} |")


if __name__ == "__main__":
    main()

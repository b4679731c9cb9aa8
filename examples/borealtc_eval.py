"""Evaluate the classifiers on the real BorealTC data: both protocols, IMU only and IMU + motor.

    .venv/bin/python examples/borealtc_eval.py [--borealtc ../shared/data/borealtc] [--out DIR]

Run-held-out (honest: no run in train and test) and the dataset paper's 5 s-block 5-fold
protocol (neighbouring blocks of one run fall in train and test), each with the IMU alone and
with the motor stream (currents and wheel speeds, held on the IMU clock). Writes
``DIR/borealtc.json`` and a Markdown table after every (method, protocol, channels) row, and
skips the rows already in the JSON, so an interrupted run resumes. Numbers:
docs/results/2026-12-15-classifiers-borealtc.md.
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

from classifiers import borealtc
from classifiers.evaluate import (
    BOREALTC_METHODS,
    BOREALTC_TUNING,
    CHANNEL_SETS,
    evaluate_borealtc,
    format_comparison,
    format_table,
)
from terrain_env.utils.files import write_atomic


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--borealtc", default=str(borealtc.default_root()))
    ap.add_argument("--methods", nargs="+", default=list(BOREALTC_METHODS))
    ap.add_argument("--protocols", nargs="+", default=list(borealtc.PROTOCOLS))
    ap.add_argument("--channels", nargs="+", default=list(CHANNEL_SETS))
    ap.add_argument("--seed", type=int, default=20000, help="seed of every model")
    ap.add_argument("--no-tune", action="store_true",
                    help="skip the inner-split grids of BOREALTC_TUNING")
    ap.add_argument("--max-folds", type=int, default=None)
    ap.add_argument("--out", default="borealtc_results")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "borealtc.json"
    rows = json.loads(path.read_text()) if path.is_file() else []
    done = {(r["method"], r["protocol"], r["channels"]) for r in rows}
    warnings.filterwarnings("ignore", message="(skipping|class folder)")  # listed in each row
    for protocol in args.protocols:
        for channels in args.channels:
            for method in args.methods:
                if (method, protocol, channels) in done:
                    continue
                rows += evaluate_borealtc(args.borealtc, [method], protocol, channels,
                                          random_state=args.seed, max_folds=args.max_folds,
                                          tune=None if args.no_tune else BOREALTC_TUNING,
                                          verbose=True)
                write_atomic(path, json.dumps(rows, indent=1, default=str))
                write_atomic(out / "borealtc.md", format_table(rows) + "\n")
                print(format_table(rows[-1:], paper=False), flush=True)
    for protocol in args.protocols:
        print(f"\n{protocol}:\n{format_comparison(rows, protocol)}", flush=True)


if __name__ == "__main__":
    main()

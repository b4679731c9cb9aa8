"""Evaluate the classifiers on the real BorealTC data, under both protocols.

    .venv/bin/python examples/borealtc_eval.py [--borealtc ../shared/data/borealtc] [--out DIR]

Run-held-out first (honest: no run in train and test), then the dataset paper's 5 s-block 5-fold
protocol (neighbouring blocks of one run fall in train and test). Writes a JSON and a Markdown
table; the numbers are in docs/results/2026-12-13-classifiers-borealtc.md.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from classifiers import borealtc
from classifiers.evaluate import BOREALTC_METHODS, evaluate_borealtc, format_table
from terrain_env.utils.files import write_atomic


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--borealtc", default=str(borealtc.default_root()))
    ap.add_argument("--methods", nargs="+", default=list(BOREALTC_METHODS))
    ap.add_argument("--protocols", nargs="+", default=["run", "block"])
    ap.add_argument("--max-folds", type=int, default=None)
    ap.add_argument("--out", default="borealtc_results")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for protocol in args.protocols:
        for method in args.methods:
            rows += evaluate_borealtc(args.borealtc, [method], protocol,
                                      max_folds=args.max_folds, verbose=True)
            write_atomic(out / "borealtc.json", json.dumps(rows, indent=1, default=str))
            write_atomic(out / "borealtc.md", format_table(rows) + "\n")
            print(format_table(rows), flush=True)
    for name, acc in borealtc.PAPER_RESULTS.items():
        print(f"reference: {name}: {acc:.2f} %")


if __name__ == "__main__":
    main()

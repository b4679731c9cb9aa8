"""``env.step`` ratios of this checkout against another commit, measured in one run.

Machines differ (the rover's ratio is 0.81-0.85x on one and 0.91x on another), so a speed claim
about a change holds only when both commits run on one machine, interleaved:

    python bench/compare_commits.py --base 61ea8ac [--rounds 3 --steps 1500 --repeats 3]

checks ``--base`` out into a temporary git worktree, then runs ``bench/env_step.py`` of each
tree in turn (``rounds`` times, alternating, same Python and packages), keeps each case's best
ratio per tree and prints both with the machine's CPU and cache sizes.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_ROW = re.compile(r"^\| (.+?) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \|$")


def cpu_info() -> str:
    """CPU model and cache sizes (``lscpu``), or the platform string where it is missing."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        import platform

        return platform.processor() or platform.machine()
    keep = ("Model name", "CPU(s)", "L1d cache", "L2 cache", "L3 cache")
    return "; ".join(line.split(":", 1)[0].strip() + ": " + line.split(":", 1)[1].strip()
                     for line in out.splitlines() if line.split(":", 1)[0].strip() in keep)


def run_tree(tree: Path, steps: int, repeats: int) -> dict[str, tuple[float, float, float]]:
    """case -> (env us, bare us, ratio) from one run of ``tree``'s benchmark."""
    env = {**os.environ, "PYTHONPATH": str(tree), "MUJOCO_GL": os.environ.get("MUJOCO_GL",
                                                                              "egl")}
    out = subprocess.run([sys.executable, "bench/env_step.py", "--steps", str(steps),
                          "--repeats", str(repeats)], cwd=tree, env=env, capture_output=True,
                         text=True)
    if out.returncode:
        raise RuntimeError(f"benchmark of {tree} failed:\n{out.stderr[-2000:]}")
    rows = {}
    for line in out.stdout.splitlines():
        m = _ROW.match(line.strip())
        if m:
            rows[m[1]] = (float(m[2]), float(m[3]), float(m[4]))
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--base", required=True, help="commit to compare against (any git rev)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating runs of each tree")
    ap.add_argument("--steps", type=int, default=1500, help="env steps per repeat")
    ap.add_argument("--repeats", type=int, default=3, help="repeats per case and run")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        subprocess.run(["git", "worktree", "add", "--detach", str(base), args.base], cwd=ROOT,
                       check=True, capture_output=True)
        try:
            best: dict[str, dict[str, tuple[float, float, float]]] = {"base": {}, "this": {}}
            for _ in range(args.rounds):
                for name, tree in (("base", base), ("this", ROOT)):
                    for case, r in run_tree(tree, args.steps, args.repeats).items():
                        if case not in best[name] or r[2] > best[name][case][2]:
                            best[name][case] = r
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT,
                           capture_output=True)
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                         text=True).stdout.strip()
    print(f"machine: {cpu_info()}")
    print(f"best of {args.rounds} alternating runs x {args.repeats} repeats, {args.steps} steps")
    print(f"| case | {args.base} env.step (us) | ratio | {rev} env.step (us) | ratio | "
          "this / base |")
    print("| --- | --- | --- | --- | --- | --- |")
    for case, (e0, _, r0) in best["base"].items():
        if case in best["this"]:
            e1, _, r1 = best["this"][case]
            print(f"| {case} | {e0:.0f} | {r0:.2f} | {e1:.0f} | {r1:.2f} | {r1 / r0:.3f} |")


if __name__ == "__main__":
    main()

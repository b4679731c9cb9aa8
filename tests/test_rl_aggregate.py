"""examples/rl_aggregate.py on hand-written rl_compare folders (known gaps, intervals, wins and
refusals), and examples/rl_seeds.py end to end at a tiny budget."""

from __future__ import annotations

import csv
import importlib
import json
import math
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType

import pytest
from scipy import stats

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
EVAL = list(range(20_000, 20_010))
BLIND = [10.0 + 0.3 * ((7 * i) % 10) for i in range(len(EVAL))]  # varies by episode
CLF = "runs/belief/rover_sarcevic_w0.5.safetensors"
FOLDERS = {"blind": ("blind", "none"), "oracle": ("oracle", "oracle"),
           "classifier": ("classifier", "rover_sarcevic_w0.5"),
           "oracle-trained": ("oracle", "rover_sarcevic_w0.5")}


def _import(name: str) -> ModuleType:
    if str(EXAMPLES) not in sys.path:
        sys.path.insert(0, str(EXAMPLES))
    return importlib.import_module(name)


@pytest.fixture(scope="module")
def agg() -> Iterator[ModuleType]:
    yield _import("rl_aggregate")


def write_run(root: Path, seed: int, gaps: dict[str, Callable[[int], float]],
              layout: str = "sarcevic2023", eval_seeds: list[int] | None = None,
              steps: int = 100_000) -> Path:
    """An rl_compare.py folder: agent config.json files and eval_*/episodes.csv, with the
    return of each agent = blind + gaps[agent](episode index)."""
    folder = root / f"seed{seed}"
    seeds = eval_seeds or EVAL
    agents = {"blind", "oracle", *(k for k in ("classifier",) if k in gaps)}
    for name in agents:
        (folder / name).mkdir(parents=True)
        cfg = {"robot": "rover", "belief": CLF if name == "classifier" else name, "seed": seed,
               "algo": "ppo", "steps": steps, "n_envs": 4, "normalize": True,
               "obs_fields": None, "env_kwargs": {"action_mode": "speed", "frame_skip": 24}}
        (folder / name / "config.json").write_text(json.dumps(cfg))
    for name, (controller, belief) in FOLDERS.items():
        if name != "blind" and name not in gaps:
            continue
        (folder / f"eval_{name}").mkdir()
        with open(folder / f"eval_{name}" / "episodes.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["controller", "belief", "seed", "layout", "return", "success", "falls"])
            for i, s in enumerate(seeds):
                ret = BLIND[i % len(BLIND)] + (gaps[name](i) if name != "blind" else 0.0)
                w.writerow([controller, belief, s, layout, repr(ret), 1, 0])
    (folder / "rl_compare.md").write_text("table\n")
    return folder


def const(v: float) -> Callable[[int], float]:
    return lambda i: v


def test_constant_gaps_give_zero_width_intervals(agg, tmp_path) -> None:
    runs = [write_run(tmp_path, s, {"oracle": const(1.0), "classifier": const(0.5),
                                    "oracle-trained": const(0.25)}) for s in range(3)]
    rows = {(r.comparison, r.scope): r for r in agg.aggregate(agg.load_runs(runs))}
    for s in range(3):
        r = rows[("oracle", f"seed {s}")]
        assert r.episodes == 10 and r.gap == pytest.approx(1.0)
        assert r.boot_low == pytest.approx(1.0) and r.boot_high == pytest.approx(1.0)
    o, c, d = (rows[(k, "over seeds")] for k in ("oracle", "classifier", "deployed"))
    assert o.seeds == 3 and o.episodes == 30
    assert (o.gap, o.t_low, o.t_high, o.boot_low, o.boot_high) == pytest.approx((1.0,) * 5)
    assert (o.wins, o.losses) == (3, 0) and math.isnan(o.share)
    assert (c.share, c.share_low, c.share_high) == pytest.approx((0.5,) * 3)
    assert (d.gap, d.share) == pytest.approx((0.25, 0.25))


def test_gaps_varying_over_seeds_t_interval_and_win_counts(agg, tmp_path) -> None:
    # oracle gaps 1, 2, 3 (constant within a seed); classifier: a win, a loss, one n.s.
    clf = [const(0.5), const(-0.5), lambda i: 1.0 if i % 2 else -1.0]
    runs = [write_run(tmp_path, s, {"oracle": const(s + 1.0), "classifier": clf[s]})
            for s in range(3)]
    rows = {(r.comparison, r.scope): r for r in agg.aggregate(agg.load_runs(runs))}
    o = rows[("oracle", "over seeds")]
    half = stats.t.ppf(0.975, 2) * 1.0 / math.sqrt(3)
    assert o.gap == pytest.approx(2.0)
    assert (o.t_low, o.t_high) == pytest.approx((2.0 - half, 2.0 + half))
    assert 1.0 <= o.boot_low < 2.0 < o.boot_high <= 3.0  # resampled means of 1, 2, 3
    assert (o.wins, o.losses) == (3, 0)
    c = rows[("classifier", "over seeds")]
    assert (c.wins, c.losses) == (1, 1)
    n_s = rows[("classifier", "seed 2")]
    assert n_s.boot_low < 0 < n_s.boot_high and not n_s.significant
    assert c.share == pytest.approx(0.0 / 2.0)


def test_markdown_csv_and_determinism(agg, tmp_path) -> None:
    runs = [write_run(tmp_path / "r", s, {"oracle": const(1.0 + 0.1 * s),
                                          "classifier": lambda i: 0.3 * (i % 3)})
            for s in range(4)]
    out, table = tmp_path / "o" / "summary.md", tmp_path / "o" / "summary.csv"
    assert agg.main([*map(str, runs), "--out", str(out), "--csv", str(table)]) == 0
    text, rows = out.read_text(), table.read_text()
    assert "## sarcevic2023" in text and "seeds 20000-20009 (report block)" in text
    assert "| oracle − blind | 4 | +1.15 |" in text and "4 / 0 / 0" in text
    assert "oracle agent, classifier belief" not in text  # no deployment evaluated
    header = next(csv.reader(rows.splitlines()))
    assert tuple(header) == agg.CSV_FIELDS
    assert agg.main([*map(str, reversed(runs)), "--out", str(out), "--csv", str(table)]) == 0
    assert out.read_text() == text and table.read_text() == rows


def test_share_undefined_without_an_oracle_gap(agg, tmp_path) -> None:
    runs = [write_run(tmp_path, s, {"oracle": const(1.0 if s else -1.0),
                                    "classifier": const(0.5)}) for s in range(3)]
    c = {(r.comparison, r.scope): r for r in agg.aggregate(agg.load_runs(runs))}[
        ("classifier", "over seeds")]
    assert c.share == pytest.approx(0.5 / (1 / 3))
    assert math.isnan(c.share_low) and math.isnan(c.share_high)
    loaded = agg.load_runs(runs)
    table = agg.markdown(loaded, agg.aggregate(loaded), 2000, 0)
    assert "| — (oracle gap n.s.) |" in table and "1.50 [—]" not in table


def test_refuses_one_training_seed(agg, tmp_path) -> None:
    run = write_run(tmp_path, 0, {"oracle": const(1.0)})
    with pytest.raises(ValueError, match="1 training seed.*at least 2"):
        agg.load_runs([run])


def test_refuses_evaluation_seeds_in_the_train_block(agg, tmp_path) -> None:
    runs = [write_run(tmp_path, s, {"oracle": const(1.0)}, eval_seeds=list(range(5, 15)))
            for s in range(2)]
    with pytest.raises(ValueError, match=r"eval_blind/episodes.csv: evaluation seed 5 is in "
                                         r"the train block"):
        agg.load_runs(runs)


def test_refuses_broken_pairing(agg, tmp_path) -> None:
    runs = [write_run(tmp_path, s, {"oracle": const(1.0)}) for s in range(2)]
    path = runs[1] / "eval_oracle" / "episodes.csv"
    path.write_text(path.read_text().replace(",20003,", ",20013,"))
    with pytest.raises(ValueError, match=r"pairing broken: .*seed1/eval_oracle/episodes.csv "
                                         r"and .*seed1/eval_blind/episodes.csv.*\[20003, "
                                         r"20013\]"):
        agg.load_runs(runs)


def test_refuses_mixed_budgets_duplicates_and_bad_training_seeds(agg, tmp_path, capsys
                                                                 ) -> None:
    a = write_run(tmp_path / "a", 0, {"oracle": const(1.0)})
    b = write_run(tmp_path / "b", 1, {"oracle": const(1.0)}, steps=256)
    with pytest.raises(ValueError, match="has steps 256 .* must share it"):
        agg.load_runs([a, b])
    c = write_run(tmp_path / "c", 0, {"oracle": const(1.0)})
    with pytest.raises(ValueError, match="training seed 0 on sarcevic2023 is in both"):
        agg.load_runs([a, c])
    d = write_run(tmp_path / "d", 20_000, {"oracle": const(1.0)})
    assert agg.main([str(a), str(d), "--out", str(tmp_path / "x.md")]) == 2
    assert "training seed 20000 is not in the train block" in capsys.readouterr().err
    assert not (tmp_path / "x.md").exists()


def test_rl_compare_deploys_the_oracle_agent_only_with_matching_classes(tmp_path) -> None:
    rl_compare = _import("rl_compare")
    for name, classes in (("oracle", ["sand", "concrete"]), ("same", ["concrete", "sand"]),
                          ("other", ["concrete", "grass"])):
        (tmp_path / name).mkdir()
        (tmp_path / name / "config.json").write_text(json.dumps({
            "robot": "rover", "algo": "ppo", "belief": name, "belief_classes": classes}))
    oracle = tmp_path / "oracle" / "model.zip"
    assert rl_compare._same_classes(oracle, tmp_path / "same" / "model.zip")
    assert not rl_compare._same_classes(oracle, tmp_path / "other" / "model.zip")


@pytest.fixture(scope="module")
def flat_classifier(tmp_path_factory) -> str:
    """A tiny classifier of the flat preset's materials (so the oracle agent is deployed)."""
    from classifiers import io
    from classifiers.evaluate import train_on_dataset
    from terrain_env.experiments.collect import collect

    d = tmp_path_factory.mktemp("clf")
    collect("rover", "flat", [1.0], 2, 6.0, d / "d.h5", seed=0, progress=False)
    clf, _ = train_on_dataset("sarcevic2023", d / "d.h5", 0.5,
                              {"hidden_sizes": (5,), "restarts": 1, "max_epochs": 20})
    io.save(clf, d / "flat.safetensors")
    return str(d / "flat.safetensors")


@pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py
def test_rl_seeds_tiny_budget_end_to_end(flat_classifier, tmp_path) -> None:
    rl_seeds = _import("rl_seeds")
    argv = ["--seeds", "0,1", "--layouts", "flat", "--steps", "256", "--n-envs", "1",
            "--eval-seeds", "2", "--workers", "1", "--classifier", flat_classifier,
            "--out", str(tmp_path)]
    summary = rl_seeds.main(argv)
    text = summary.read_text()
    assert "## flat" in text and "2 training seeds, 0-1 (train block)" in text
    assert "seeds 20000-20001 (report block)" in text and "| oracle − blind | 2 |" in text
    assert "| classifier − blind | 2 |" in text
    assert "| oracle agent, classifier belief − blind | 2 |" in text
    assert (tmp_path / "rl_summary.csv").is_file()
    model = tmp_path / "flat" / "seed0" / "blind" / "model.zip"
    stamp = model.stat().st_mtime_ns
    assert rl_seeds.main(argv).read_text() == text  # resumed: nothing retrained
    assert model.stat().st_mtime_ns == stamp
    with pytest.raises(ValueError, match="has steps 256, this run wants 512"):
        rl_seeds.main([*argv[:5], "512", *argv[6:]])
    with pytest.raises(ValueError, match="training seed 10000..10000 leave the train block"):
        rl_seeds.main(["--seeds", "10000", "--out", str(tmp_path / "x")])

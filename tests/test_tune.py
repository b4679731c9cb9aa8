"""The tuner, the tunable controllers' spaces, the seed blocks and compare over several
controllers: deterministic studies, resumption, the blind first trial, clear errors."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from policies.scripted.registry import (
    CONTROLLERS,
    ControllerSpec,
    get_controller,
    load_params,
)
from terrain_env.utils.seeds import block_of, block_text, check_block

pytest.importorskip("optuna")

SHORT = 120  # control steps per episode: enough to cross a stripe border at speed
LAY = "sarcevic2023"


def _tune(tmp: Path, name: str, controller: str, belief: str, trials: int, **kw):
    from terrain_env.experiments.tune import tune

    kw.setdefault("robot", "rover")
    robot = kw.pop("robot")
    return tune(robot, controller, belief, kw.pop("layouts", [LAY]), kw.pop("train_seeds", 1),
                trials, tmp / name, max_steps=SHORT, progress=False, **kw)


def _trials(path: Path) -> list[dict]:
    with open(path / "trials.csv") as f:
        return list(csv.DictReader(f))


# -- spaces ------------------------------------------------------------------------------------
@pytest.mark.parametrize("robot", sorted(CONTROLLERS))
@pytest.mark.parametrize("classes", [("concrete", "sand", "ice"),
                                     ("concrete", "grass", "unknown")])
def test_spaces_contain_the_blind_solution(robot: str, classes: tuple[str, ...]) -> None:
    const = get_controller(robot, "constant")
    start = const.default_params((), ["concrete", "sand"])
    assert const.space().contains(start)
    for name in CONTROLLERS[robot]:
        if name == "reactive":
            continue  # its own tests (tests/test_reactive.py)
        cls = get_controller(robot, name)
        cl = classes if cls.uses_belief else ()
        space = cls.space(cl)
        point = cls.blind_params(start, cl)
        assert point is not None and space.contains(point), name
        assert space.contains(cls.default_params(cl, ["concrete", "sand"])), name


def test_space_errors_name_the_key() -> None:
    space = get_controller("rover", "scheduler").space(("concrete", "sand"))
    good = get_controller("rover", "scheduler").default_params(("concrete", "sand"))
    with pytest.raises(ValueError, match="speed.sand"):
        space.validate({**good, "speed.sand": 9.0})
    with pytest.raises(ValueError, match=r"missing \['speed.concrete'\]"):
        space.validate({k: v for k, v in good.items() if k != "speed.concrete"})
    with pytest.raises(ValueError, match="unknown controller 'fast'.*constant"):
        get_controller("rover", "fast")


def test_rover_speeds_end_at_the_robots_top_speed(tmp_path: Path) -> None:
    """The Husky (1 m/s) is not tuned over speeds its drive would clip; defaults from the
    Jackal's table are brought inside; values for a faster robot are refused, named."""
    from terrain_env.envs import RoverEnv
    from terrain_env.experiments.compare import top_speed

    assert top_speed("rover", {"robot": "husky"}) == 1.0
    assert top_speed("rover", {}) == 2.0 and top_speed("quadruped", {}) is None
    classes = ("concrete", "sand", "unknown")
    for name in ("constant", "scheduler", "reactive"):
        cls = get_controller("rover", name)
        cl = classes if cls.uses_belief else ()
        space = cls.space(cl, top_speed=1.0)
        speeds = [p for p in space.params if "speed" in p.name or p.name.startswith("v_")]
        assert speeds and all(p.high == 1.0 for p in speeds), name
        assert space.contains(cls.default_params(cl, ["concrete", "grass"], 1.0)), name
        wide = {p.name: p.high for p in cls.space(cl).params}
        assert all(wide[p.name] == 2.0 for p in speeds), name
    with pytest.raises(ValueError, match="top_speed must be in"):
        get_controller("rover", "constant").space(top_speed=5.0)
    doc = _tune(tmp_path, "t", "constant", "none", 2, env_kwargs={"robot": "husky"})
    assert 0.2 <= doc["params"]["speed"] <= 1.0
    env = RoverEnv(layout=LAY, robot="husky")
    try:
        with pytest.raises(ValueError, match=r"more than this robot's top speed \(1 m/s\).*"
                                             r"'speed' must be a number in \[0.2, 1\]"):
            ControllerSpec("rover", "constant", {"speed": 1.5})(env)
        assert ControllerSpec("rover", "constant", {"speed": 0.9})(env) is not None
    finally:
        env.close()


# -- seed blocks -------------------------------------------------------------------------------
def test_seed_blocks() -> None:
    assert block_of(0) == "train" and block_of(10_000) == "selection"
    assert block_of(19_999) == "selection" and block_of(20_000) == "report"
    assert list(check_block(10_000, 3, "selection")) == [10_000, 10_001, 10_002]
    with pytest.raises(ValueError, match=r"9999..10000 leave the train block"):
        check_block(9_999, 2, "train")
    with pytest.raises(ValueError, match="unknown seed block"):
        check_block(0, 1, "test")
    assert block_text(20_000, 20) == "seeds 20000-20019 (report block)"


def test_compare_refuses_training_seeds(tmp_path: Path) -> None:
    from terrain_env.experiments.compare import compare

    with pytest.raises(ValueError, match="train block"):
        compare("rover", "constant", "none", [LAY], 2, tmp_path / "c", seed_offset=5)
    with pytest.raises(ValueError, match="leave the selection block"):
        compare("rover", "constant", "none", [LAY], 3, tmp_path / "c", seed_offset=19_998)


# -- the tuner ---------------------------------------------------------------------------------
def test_tuner_is_deterministic_and_resumes(tmp_path: Path) -> None:
    a = _tune(tmp_path, "a", "scheduler", "oracle", 4, constant={"speed": 1.0})
    b = _tune(tmp_path, "b", "scheduler", "oracle", 4, constant={"speed": 1.0})
    assert a["params"] == b["params"] and a["score"] == b["score"]
    assert _trials(tmp_path / "a") == _trials(tmp_path / "b")
    da = json.loads((tmp_path / "a" / "params.json").read_text())
    db = json.loads((tmp_path / "b" / "params.json").read_text())
    assert da == db
    # interrupted after 2 trials, resumed to 4: the same study as one run straight through
    _tune(tmp_path, "c", "scheduler", "oracle", 2, constant={"speed": 1.0})
    c = _tune(tmp_path, "c", "scheduler", "oracle", 4, constant={"speed": 1.0})
    assert _trials(tmp_path / "c") == _trials(tmp_path / "a") and c["params"] == a["params"]
    # another sampler seed draws other trials
    d = _tune(tmp_path, "d", "scheduler", "oracle", 4, constant={"speed": 1.0}, seed=1)
    assert _trials(tmp_path / "d")[1] != _trials(tmp_path / "a")[1]
    assert d["first_trial_score"] == a["first_trial_score"]
    # a resumed study with other settings is refused
    with pytest.raises(ValueError, match="other settings"):
        _tune(tmp_path, "c", "scheduler", "oracle", 4, constant={"speed": 1.0}, sampler="random")


@pytest.mark.parametrize("robot", ["rover", "quadruped"])
def test_blind_first_trial_scores_as_the_blind_controller(tmp_path: Path, robot: str) -> None:
    from terrain_env.experiments.tune import tune

    lay = LAY if robot == "rover" else "fusion2025"
    start = get_controller(robot, "constant").default_params((), None)
    kw = dict(max_steps=SHORT, progress=False, constant=start)
    const = tune(robot, "constant", "none", [lay], 2, 1, tmp_path / "const", **kw)
    sched = tune(robot, "scheduler", "oracle", [lay], 2, 2, tmp_path / "sched", **kw)
    assert sched["first_trial"] == "blind"
    assert sched["first_trial_score"] == const["first_trial_score"] == const["score"]
    assert sched["score"] >= sched["first_trial_score"]  # the best is never below blind
    doc = json.loads((tmp_path / "sched" / "params.json").read_text())
    assert doc["robot"] == robot and doc["controller"] == "scheduler"
    assert doc["belief"] == "oracle" and doc["train_seeds"] == [0, 1] and doc["trials"] == 2
    assert doc["episodes_per_trial"] == 2 and "optuna" in doc["versions"]
    spec = load_params(tmp_path / "sched" / "params.json", robot)
    assert spec.belief_classes == tuple(doc["belief_classes"])


def test_tune_bad_input_fails_before_any_episode(tmp_path: Path) -> None:
    from terrain_env.experiments.tune import tune

    with pytest.raises(ValueError, match="acts on a belief"):
        tune("rover", "scheduler", "none", [LAY], 1, 1, tmp_path / "x")
    with pytest.raises(ValueError, match="is blind"):
        tune("rover", "constant", "oracle", [LAY], 1, 1, tmp_path / "x")
    with pytest.raises(ValueError, match="leave the train block"):
        tune("rover", "constant", "none", [LAY], 2, 1, tmp_path / "x", seed_offset=9_999)
    with pytest.raises(ValueError, match="unknown sampler"):
        tune("rover", "constant", "none", [LAY], 1, 1, tmp_path / "x", sampler="grid")
    with pytest.raises(ValueError, match="unknown controller 'pid'"):
        tune("rover", "pid", "none", [LAY], 1, 1, tmp_path / "x")
    assert not (tmp_path / "x").exists()


# -- compare over several controllers ----------------------------------------------------------
def test_compare_pairs_controllers_and_beliefs(tmp_path: Path) -> None:
    from terrain_env.experiments.compare import compare

    start = {"speed": 1.2}
    _tune(tmp_path, "const", "constant", "none", 1, constant=start)
    sched = _tune(tmp_path, "sched", "scheduler", "oracle", 2, constant=start)
    summary = compare("rover", f"constant,{tmp_path / 'sched' / 'params.json'}", "none,oracle",
                      [LAY], 2, tmp_path / "cmp", plots=False, progress=False,
                      max_steps=SHORT)
    pairs = [(s["controller"], s["belief"]) for s in summary]
    assert pairs == [("constant", "none"), ("sched", "oracle")]
    with open(tmp_path / "cmp" / "episodes.csv") as f:
        rows = list(csv.DictReader(f))
    assert {r["controller"] for r in rows} == {"constant", "sched"} and len(rows) == 4
    text = (tmp_path / "cmp" / "summary.md").read_text()
    assert "skipped constant with belief oracle" in text and "selection block" in text
    # the tuned table drives the same episodes on held-out seeds as the tuner's values do
    spec = ControllerSpec("rover", "scheduler", sched["params"],
                          belief_classes=tuple(sched["belief_classes"]))
    assert spec.params == load_params(tmp_path / "sched" / "params.json").params


def test_compare_refuses_params_for_another_robot_or_classes(tmp_path: Path) -> None:
    from terrain_env.experiments.compare import compare

    _tune(tmp_path, "sched", "scheduler", "oracle", 1, constant={"speed": 1.0})
    path = tmp_path / "sched" / "params.json"
    with pytest.raises(ValueError, match="tuned for the rover, not the quadruped"):
        compare("quadruped", str(path), "oracle", ["fusion2025"], 1, tmp_path / "q")
    with pytest.raises(ValueError, match="tuned for belief classes"):
        compare("rover", str(path), "oracle", ["mixed"], 1, tmp_path / "m", progress=False)
    doc = json.loads(path.read_text())
    doc["params"]["speed.sand"] = 7.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="speed.sand"):
        load_params(bad)
    bad.write_text("{}")
    with pytest.raises(ValueError, match="not a params file"):
        load_params(bad)
    assert not (tmp_path / "m").exists() and not (tmp_path / "q").exists()


def test_cli_tune_and_layout_errors(tmp_path: Path, capsys) -> None:
    from terrain_env.cli import main

    main(["tune", "--controller", "constant", "--trials", "1", "--train-seeds", "1",
          "--max-steps", str(SHORT), "--out", str(tmp_path / "t")])
    assert (tmp_path / "t" / "params.json").is_file()
    with pytest.raises(SystemExit):
        main(["tune", "--controller", "constant", "--layouts",
              '{"kind": "stripes", "materials": ["sand"], "lenght_m": 3}', "--out",
              str(tmp_path / "u")])
    assert "lenght_m" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["compare", "--controller", "constant", "--belief", "none", "--seeds", "1",
              "--episodes-seed-offset", "3", "--out", str(tmp_path / "v")])
    assert e.value.code == 2 and "train block" in capsys.readouterr().err


def test_recheck_keeps_the_best_finalist_on_more_seeds(tmp_path: Path) -> None:
    a = _tune(tmp_path, "a", "scheduler", "oracle", 4, constant={"speed": 1.0},
              recheck_seeds=2, recheck_top=2)
    r = a["recheck"]
    assert r["seeds"] == [1, 2] and r["top"] == 2  # the training seeds after the tuning one
    scores = {int(k): v for k, v in r["scores"].items()}
    assert 0 in scores and len(scores) in (2, 3)  # the 2 best and the blind first trial
    best = max(scores, key=lambda k: (scores[k]["combined"], -k))
    g = r.get("guard")
    if best == 0:
        assert g is None and r["kept"] == 0
    else:  # the guard: the best finalist against the blind trial, paired on the recheck seeds
        assert g["candidate"] == best and g["level"] == 0.95
        assert g["passed"] == (g["low"] > 0)
        assert r["kept"] == (best if g["passed"] else 0)
    assert a["best_trial"] == r["kept"]
    for v in scores.values():
        assert v["combined"] == pytest.approx((v["tuning"] + 2 * v["recheck"]) / 3)
    b = _tune(tmp_path, "b", "scheduler", "oracle", 4, constant={"speed": 1.0},
              recheck_seeds=2, recheck_top=2)
    assert b["recheck"] == r and b["params"] == a["params"]
    with pytest.raises(ValueError, match="recheck seeds 9999..10000 leave the train block"):
        _tune(tmp_path, "c", "constant", "none", 1, seed_offset=9_998, recheck_seeds=2)


def test_recheck_guard_keeps_blind_unless_a_finalist_beats_it(monkeypatch) -> None:
    from terrain_env.experiments import tune as tune_mod

    class T:  # the fields of an Optuna trial that _recheck reads
        def __init__(self, number, value):
            self.number, self.value, self.params = number, value, {"x": float(number)}

    table: dict[int, list[float]] = {}

    class Checker:  # trial k's recheck returns are table[k], episode by episode
        robot = controller = mode = layouts = okw = classes = executor = max_steps = None
        env_kwargs: dict = {}

        def __init__(self, *a, **k):
            pass

        def rows(self, params):
            return [{"return": v} for v in table[int(params["x"])]]

    monkeypatch.setattr(tune_mod, "Objective", Checker)
    trials = [T(0, 1.0), T(1, 5.0), T(2, 4.0)]  # trial 0: the blind first trial
    blind = [0.0, 3.0, -3.0, 1.0]
    cases = [
        ({1: [v + 0.5 for v in blind], 2: [v + 0.2 for v in blind]}, 1, True),  # +0.5 always
        ({1: [v - 0.5 for v in blind], 2: [v - 1.0 for v in blind]}, 0, False),  # worse
        ({1: [3.0, 1.0, -2.0, 1.2], 2: [v - 1.0 for v in blind]}, 0, False),  # +0.3, noisy
    ]
    for finalists, kept, passed in cases:
        table.clear()
        table.update({0: blind, **finalists})
        keep, r = tune_mod._recheck(trials, 4, 2, True, [0], Checker())
        assert keep.number == r["kept"] == kept
        assert (r.get("guard") or {}).get("passed") == passed
    assert r["guard"]["candidate"] == 1 and r["guard"]["low"] < 0 < r["guard"]["gap"]
    # top=1 (the default): the best trial alone is rechecked; when it is the blind one,
    # nothing is driven again
    table.clear()
    keep, r = tune_mod._recheck([T(0, 9.0), T(1, 5.0)], 4, 1, True, [0], Checker())
    assert keep.number == r["kept"] == 0 and r["scores"] == {} and "guard" not in r


def test_compare_tunes_the_oracle_in_the_shape_it_is_compared_in(tmp_path: Path,
                                                                   monkeypatch) -> None:
    """Beside a multi-label classifier the oracle speaks labels; its scheduler is tuned so."""
    from terrain_env.experiments import compare as cmp
    from terrain_env.experiments import tune as _  # noqa: F401  (binds the unpatched helper)
    from terrain_env.terrain.labels import LABEL_NAMES

    # as if a multi-label classifier were among the beliefs: compare's oracle speaks labels
    monkeypatch.setattr(cmp, "_oracle_classes", lambda modes: {"classes": LABEL_NAMES})
    rows = cmp.compare("quadruped", "scheduler", "oracle", ["bai2019"], 1, tmp_path / "c",
                       plots=False, progress=False, max_steps=SHORT, tune_trials=1,
                       tune_seeds=1)
    doc = json.loads((tmp_path / "c" / "tune" / "scheduler_oracle" / "params.json").read_text())
    assert doc["belief_classes"] == list(LABEL_NAMES) and len(rows) == 1


class _RobotProbe:
    """A controller factory that records which rover model each episode drove."""

    seen: list[str] = []

    def __init__(self, env) -> None:
        _RobotProbe.seen.append(env.unwrapped.robot.name)

    def act(self, obs, info):
        import numpy as np

        return np.array([0.5, 0.0], np.float32)


def test_env_kwargs_reach_every_episode_and_the_tuned_params(tmp_path: Path, capsys) -> None:
    from terrain_env.cli import main
    from terrain_env.experiments.compare import compare, merge_env_kwargs

    husky = {"robot": "husky"}
    _RobotProbe.seen = []
    compare("rover", _RobotProbe, "none", [LAY], 2, tmp_path / "c", max_steps=20,
            progress=False, plots=False, env_kwargs=husky)
    assert _RobotProbe.seen == ["husky", "husky"]
    doc = _tune(tmp_path, "t", "constant", "none", 1, env_kwargs=husky)
    assert doc["env_kwargs"] == husky
    params = str(tmp_path / "t" / "params.json")
    rows = compare("rover", params, "none", [LAY], 1, tmp_path / "d", max_steps=20,
                   progress=False, plots=False, env_kwargs=husky)
    assert len(rows) == 1
    # values tuned on the Husky are not compared on another rover, and the reverse
    with pytest.raises(ValueError, match="tuned with env_kwargs {'robot': 'husky'}"):
        compare("rover", params, "none", [LAY], 1, tmp_path / "e", progress=False)
    plain = _tune(tmp_path, "p", "constant", "none", 1)
    assert "env_kwargs" not in plain
    with pytest.raises(ValueError, match="tuned with env_kwargs {}"):
        compare("rover", str(tmp_path / "p" / "params.json"), "none", [LAY], 1,
                tmp_path / "f", progress=False, env_kwargs=husky)
    # bad options: named, before any episode or folder
    with pytest.raises(ValueError, match="'layout' is set by the comparison itself"):
        compare("rover", "constant", "none", [LAY], 1, tmp_path / "g",
                env_kwargs={"layout": "flat"})
    with pytest.raises(ValueError, match="'wheel_radius': the rover env takes no such option"):
        _tune(tmp_path, "h", "constant", "none", 1, env_kwargs={"wheel_radius": 0.2})
    with pytest.raises(ValueError, match="unknown rover 'mars'|'mars'"):
        compare("rover", "constant", "none", [LAY], 1, tmp_path / "i",
                env_kwargs={"robot": "mars"})
    assert not any((tmp_path / n).exists() for n in "efghi")
    # an RL agent's own options may not be overridden
    assert merge_env_kwargs({"frame_skip": 24}, husky) == {"frame_skip": 24, **husky}
    with pytest.raises(ValueError, match="frame_skip=16: m.zip was trained with frame_skip=24"):
        merge_env_kwargs({"frame_skip": 24}, {"frame_skip": 16}, "m.zip")
    with pytest.raises(SystemExit):
        main(["compare", "--controller", "constant", "--env-kwargs", "[1]", "--out",
              str(tmp_path / "j")])
    assert "expected a JSON object" in capsys.readouterr().err

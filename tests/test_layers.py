"""Imports run one way: each layer imports only the layers below it.

Read from the source (``ast``), lazy imports inside functions included, so an arrow the wrong
way fails here before it becomes an import loop. Layers, lowest first: ``terrain_env.utils``
and ``terrain_env.terrain.labels`` (no simulator); ``classifiers`` (no simulator either);
``terrain_env.{terrain,sensors,robots,tasks}``; ``terrain_env.envs``; wrappers, registration
and ``policies``; ``terrain_env.experiments`` and the CLI.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SIMULATOR = ("mujoco", "gymnasium")
NO_SIM_TERRAIN_ENV = ("terrain_env.utils", "terrain_env.terrain.labels")

# folder (relative to the repository) -> module prefixes its modules must not import
RULES: dict[str, tuple[str, ...]] = {
    "terrain_env/envs": ("terrain_env.wrappers", "terrain_env.registration", "policies",
                         "terrain_env.experiments", "terrain_env.cli"),
    "policies": ("terrain_env.experiments", "terrain_env.cli"),
    **{f"terrain_env/{low}": ("terrain_env.envs", "terrain_env.wrappers",
                              "terrain_env.registration", "policies", "terrain_env.experiments",
                              "terrain_env.cli")
       for low in ("robots", "sensors", "tasks", "terrain")},
}
# imports that break a rule on purpose: (module file, imported module) -> why
ALLOWED: dict[tuple[str, str], str] = {}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path) -> set[str]:
    """Every module ``path`` imports (``from a import b`` gives ``a`` and ``a.b``)."""
    tree = ast.parse(path.read_text(), str(path))
    package = _module_name(path)
    if path.name != "__init__.py":
        package = package.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names if a.name != "*")
    return out


def _under(name: str, prefixes) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def _modules(folder: str) -> list[Path]:
    base = ROOT / folder
    return sorted(base.rglob("*.py")) if base.is_dir() else [base]


def _violations(folder: str, forbidden, allowed_prefixes=()) -> list[str]:
    bad = []
    for path in _modules(folder):
        rel = str(path.relative_to(ROOT))
        for name in sorted(imports_of(path)):
            if (_under(name, forbidden) and not _under(name, allowed_prefixes)
                    and (rel, name) not in ALLOWED):
                bad.append(f"{rel} imports {name}")
    return bad


@pytest.mark.parametrize("folder", sorted(RULES))
def test_no_upward_imports(folder):
    assert _violations(folder, RULES[folder]) == []


@pytest.mark.parametrize("folder", ["classifiers", "terrain_env/utils",
                                    "terrain_env/terrain/labels.py"])
def test_no_simulator_below_the_envs(folder):
    """The classifiers (and the utilities they use) run without MuJoCo or gymnasium envs:
    from ``terrain_env`` only ``utils`` and the label names."""
    assert _violations(folder, ("terrain_env",), NO_SIM_TERRAIN_ENV) == []
    assert _violations(folder, SIMULATOR) == []


def test_import_classifiers_does_not_load_mujoco():
    code = ("import pkgutil, importlib, sys, classifiers\n"
            "for m in pkgutil.walk_packages(classifiers.__path__, 'classifiers.'):\n"
            "    importlib.import_module(m.name)\n"
            "import terrain_env.utils.files, terrain_env.terrain.labels\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'mujoco'"
            " or m.startswith('terrain_env.envs')))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_label_names_have_one_owner():
    import classifiers
    import classifiers.base
    from terrain_env.terrain import labels
    from terrain_env.terrain.materials import MATERIALS

    assert classifiers.LABEL_NAMES is labels.LABEL_NAMES is classifiers.base.LABEL_NAMES
    assert all(len(m.labels) == len(labels.LABEL_NAMES) for m in MATERIALS.values())


def test_the_checker_sees_imports():
    """``imports_of`` sees lazy imports and ``from package import module``."""
    names = imports_of(ROOT / "policies/rl.py")
    assert "terrain_env.utils.files" in names and "terrain_env.wrappers.belief" in names
    assert "classifiers.models.fusion" in imports_of(ROOT / "classifiers/models/__init__.py")

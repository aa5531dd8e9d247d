"""The package's layers: imports point one way, and the physics layer knows no Gymnasium."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core, layout

ROOT = Path(__file__).resolve().parents[1] / "bigfoot_gym"
#: The layers, bottom first: a module may import its own layer and the ones below it.
LAYERS = (
    ("argtypes", "_lazy", "_numba_cache"),
    ("model",),
    ("derivation", "_generated"),
    ("sim",),
    ("actuation",),
    ("analysis", "envs", "render"),
    ("registration", "cli", "__init__", "__main__"),
)


def _layer(module: str) -> int:
    """Layer index of a module path relative to the package (``sim.core`` -> 3)."""
    top = module.split(".")[0]
    for k, names in enumerate(LAYERS):
        if top in names:
            return k
    raise AssertionError(f"bigfoot_gym.{module} is in no layer of LAYERS")


def _imports(path: Path) -> list[str]:
    """Every ``bigfoot_gym.*`` module the file imports, at any depth (lazy imports too)."""
    tree = ast.parse(path.read_text())
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        out += [n for n in names if n == "bigfoot_gym" or n.startswith("bigfoot_gym.")]
    return out


SOURCES = sorted(p for p in ROOT.rglob("*.py") if "__pycache__" not in p.parts)


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_point_down(path):
    rel = ".".join(path.relative_to(ROOT).with_suffix("").parts)
    if rel == "__init__":
        return  # the package's front door re-exports from every layer
    own = _layer(rel)
    for name in _imports(path):
        if name == "bigfoot_gym":
            continue
        target = name[len("bigfoot_gym.") :]
        assert _layer(target) <= own, f"bigfoot_gym.{rel} imports {name} from a higher layer"


def test_the_physics_layer_knows_no_gymnasium():
    for path in sorted((ROOT / "sim").glob("*.py")):
        text = path.read_text().lower()
        assert "gymnasium" not in text, path
        for word in ("reward", "observation"):
            assert word not in text, f"{path.name} mentions {word!r}"


def test_nothing_in_the_library_imports_the_agents():
    for path in SOURCES:
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            mods = []
            if isinstance(node, ast.ImportFrom) and node.module:
                mods = [node.module]
            elif isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            for m in mods:
                assert m.split(".")[0] not in ("agents", "bigfoot_agents"), (path, m)


# ----------------------------------------------------------------------------- scratch layout
def _span(region):
    return set(range(region[0], region[1]))


def test_scratch_regions_are_inside_the_array_and_results_overlap_nothing():
    regions = {n: getattr(layout, n) for n in dir(layout) if n.startswith("W_")}
    regions = {n: r for n, r in regions.items() if isinstance(r, tuple)}
    for name, (a, b) in regions.items():
        assert 0 <= a < b <= layout.W_SIZE, name
    for res, r in layout.W_RESULTS.items():
        for name, other in regions.items():
            if name != res:
                assert not (_span(r) & _span(other)), f"{res} overlaps {name}"


@pytest.mark.parametrize("kernel", sorted(layout.W_SCRATCH))
def test_one_kernels_scratch_regions_do_not_overlap(kernel):
    names = layout.W_SCRATCH[kernel]
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert not (_span(getattr(layout, a)) & _span(getattr(layout, b))), (kernel, a, b)


def test_an_unknown_friction_law_fails_instead_of_running_another():
    p = BigFootParams().to_array()
    y = np.zeros(core.N_Y)
    y[core.I_PHI], y[core.I_DPHI] = 0.1, -0.5
    w, dy, b = np.empty(core.W_SIZE), np.empty(core.N_Y), np.zeros(3)
    for law in (0, 1):
        p[-1] = law
        assert core.rhs(y, core.MODE_A, p, 0.0, b, w, dy)
    p[-1] = 2  # no such law
    assert not core.rhs(y, core.MODE_A, p, 0.0, b, w, dy)


# ----------------------------------------------------------------------------- kernel cache
def test_a_changed_kernel_source_clears_the_cached_kernels(tmp_path, monkeypatch):
    from bigfoot_gym import _numba_cache

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(_numba_cache, "_ROOT", tmp_path)
    for d in _numba_cache.KERNEL_DIRS:
        (tmp_path / d / "__pycache__").mkdir(parents=True)
        (tmp_path / d / "k.py").write_text("x = 1\n")
    cached = tmp_path / "envs" / "__pycache__" / "k.f-1.py311.nbi"
    cached.write_text("")
    assert _numba_cache.check()  # no stamp yet: cleared and stamped
    assert not cached.exists()
    cached.write_text("")
    assert not _numba_cache.check()  # same sources: kept
    assert cached.exists()
    (tmp_path / "sim" / "k.py").write_text("x = 2\n")  # a callee in another folder changed
    assert _numba_cache.check()
    assert not cached.exists()

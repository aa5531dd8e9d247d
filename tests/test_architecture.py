"""The package's layers: imports point one way, and the physics layer knows no Gymnasium."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core, layout

ROOT = Path(__file__).resolve().parents[1] / "bigfoot_gym"
#: The layers, bottom first: a module may import its own layer and the ones below it.
LAYERS = (
    ("argtypes", "_lazy", "_numba_cache", "_compile_notice"),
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


def test_solver_state_slots_are_distinct_and_inside_the_state():
    slots = {n: getattr(layout, n) for n in dir(layout) if n.startswith("S_")}
    width = {"S_IMPULSE": 3, "S_COIL": 3, "S_SLIP": 6}  # vectors of slots
    taken = [i for n, k in slots.items() for i in range(k, k + width.get(n, 1))]
    assert sorted(taken) == list(range(layout.N_SOLVER)), slots
    assert layout.new_solver_state().shape == (layout.N_SOLVER,)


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
        (tmp_path / d / "k.py").write_text("@njit\ndef f():\n    return 1\n")
    kernel = "from bigfoot_gym.sim.c import X\n@njit\ndef g(): ...\n"
    (tmp_path / "envs" / "k.py").write_text(kernel)
    (tmp_path / "sim" / "c.py").write_text("X = 1\n")  # constants a kernel compiles in
    (tmp_path / "sim" / "ref.py").write_text("import numpy\n")  # read by no kernel
    cached = tmp_path / "envs" / "__pycache__" / "k.f-1.py311.nbi"
    cached.write_text("")
    assert _numba_cache.check()  # no stamp yet: cleared and stamped
    assert not cached.exists()
    cached.write_text("")
    assert not _numba_cache.check()  # same sources: kept
    assert cached.exists()
    (tmp_path / "sim" / "k.py").write_text("@njit\ndef f():\n    return 2\n")  # another folder
    assert _numba_cache.check()
    assert not cached.exists()
    cached.write_text("")
    (tmp_path / "sim" / "c.py").write_text("X = 2\n")  # an imported constant changed
    assert _numba_cache.check()
    assert not cached.exists()
    cached.write_text("")
    (tmp_path / "sim" / "ref.py").write_text("import scipy\n")  # no kernel reads it
    assert not _numba_cache.check()
    assert cached.exists()


def test_the_kernel_sources_are_the_kernels_and_what_they_import():
    """What the kernel hash covers: the modules with kernels and every module they import
    (the parameter indices, the layout, the generated code), not the scipy reference or the
    drivers that only call kernels."""
    from bigfoot_gym import _numba_cache

    ks = set(_numba_cache.kernel_sources())
    assert {"model/params.py", "sim/layout.py", "_generated/kernels.py", "sim/field.py"} <= ks
    assert {"sim/hybrid.py", "envs/_kernels.py", "actuation/pulse.py"} <= ks
    assert not {"sim/reference.py", "sim/simulate.py", "sim/trajectory.py"} & ks
    root = _numba_cache._ROOT
    for rel in ("sim/reference.py", "sim/simulate.py", "sim/trajectory.py"):
        assert "@njit" not in (root / rel).read_text(), rel


# ----------------------------------------------------------------------- the paper's constants
#: Names that hold one of the paper's settings (a field direction, an off time, a slope step).
_SETTING_NAMES = {"phi_m", "psi_m", "t_off", "phi_m_deg", "psi_m_deg", "t_off_ms", "step_deg"}
_SETTING_NAMES |= {"slope_step_deg", "pulse_lengths_ms", "pulse_areas_ms"}
_SETTING_OPTIONS = {"--phi-m", "--psi-m", "--t-off", "--step"}
#: A constant or field whose name holds one of these is one of those settings.
_SETTING_WORDS = ("phi_m", "psi_m", "t_off", "step_deg", "pulse_lengths", "pulse_areas")
#: The paper's grid, in ms and in s.
_GRIDS = {(5.0, 22.5, 40.0), (2.0, 4.0, 6.0, 8.0, 10.0)}
_GRIDS |= {tuple(v * 1e-3 for v in g) for g in _GRIDS}
#: The one module that states them.
_OWNER = ROOT / "actuation" / "paper.py"


def _number(node) -> float | None:
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        v = _number(node.operand)
        return None if v is None else -v
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return float(node.value)
    return None


def _value(node) -> float | None:
    """A nonzero number (zero field angles and off times mean "none", not a setting)."""
    v = _number(node)
    return None if v == 0.0 else v


def _restatements(tree) -> list[str]:
    """Where a tree states one of the paper's constants by its value (line: what)."""
    found = []
    for node in ast.walk(tree):
        line = getattr(node, "lineno", 0)
        if isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if name == "radians" and node.args and _number(node.args[0]) in (60.0, 20.0, 0.5):
                found.append(f"{line}: radians({_number(node.args[0]):g})")
            is_option = node.args and isinstance(node.args[0], ast.Constant)
            if name == "add_argument" and is_option and node.args[0].value in _SETTING_OPTIONS:
                for kw in node.keywords:
                    if kw.arg == "default" and _number(kw.value) is not None:
                        found.append(f"{line}: {node.args[0].value} default")
            for kw in node.keywords:
                if kw.arg in _SETTING_NAMES and _value(kw.value) is not None:
                    found.append(f"{line}: {kw.arg}={_value(kw.value):g}")
        elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult):
            nums = {_number(node.left), _number(node.right)}
            other = node.right if _number(node.left) is not None else node.left
            text = ast.unparse(other)
            if nums & {60.0, 20.0} and ("DEG" in text or "pi" in text):
                found.append(f"{line}: {ast.unparse(node)}")
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = node.args
            pos = a.posonlyargs + a.args
            pairs = list(zip(pos[len(pos) - len(a.defaults) :], a.defaults))
            pairs += [(k, d) for k, d in zip(a.kwonlyargs, a.kw_defaults) if d is not None]
            for arg, default in pairs:
                if arg.arg in _SETTING_NAMES and _value(default) is not None:
                    found.append(f"{line}: {node.name}({arg.arg}={_value(default):g})")
        elif isinstance(node, (ast.Assign, ast.AnnAssign)) and node.value is not None:
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                named = isinstance(t, ast.Name) and any(w in t.id.lower() for w in _SETTING_WORDS)
                number = _value(node.value) is not None or isinstance(node.value, ast.Tuple)
                if named and number:
                    found.append(f"{line}: {t.id} = {ast.unparse(node.value)}")
        elif isinstance(node, ast.Dict):
            for k, v in zip(node.keys, node.values):
                is_key = isinstance(k, ast.Constant) and k.value in _SETTING_NAMES
                if is_key and _value(v) is not None:
                    found.append(f"{line}: {{{k.value!r}: {_value(v):g}}}")
        elif isinstance(node, ast.Tuple):
            values = tuple(_number(e) for e in node.elts)
            if None not in values and any(
                len(g) == len(values) and all(map(math.isclose, g, values)) for g in _GRIDS
            ):
                found.append(f"{line}: the grid {ast.unparse(node)}")
    return found


_CONSTANT_SOURCES = [p for p in SOURCES if p != _OWNER and "_generated" not in p.parts]
_CONSTANT_SOURCES += sorted((ROOT.parent / "agents").rglob("*.py"))


@pytest.mark.parametrize("path", _CONSTANT_SOURCES, ids=lambda p: str(p.relative_to(ROOT.parent)))
def test_the_papers_constants_are_stated_once(path):
    found = _restatements(ast.parse(path.read_text()))
    assert not found, (
        f"{path.name} restates the paper's constants (see actuation/paper.py): {found}"
    )


def test_the_restatement_check_finds_restatements():
    code = """
DEG = math.pi / 180.0
PHI = 60.0 * DEG
grid = (5.0, 22.5, 40.0)
areas = (2e-3, 4e-3, 6e-3, 8e-3, 10e-3)
def ladder(setting, *, t_off: float = 0.06, step: float = math.radians(0.5)): ...
SCHEMES = {"constant-pulse-wave": {"trigger": "period", "t_off": 0.06}}
p.add_argument("--phi-m", type=float, default=60.0)
make(psi_m=20 * math.pi / 180)
class Config:
    slope_step_deg: float = 0.5
LADDER_STEP_DEG = 0.5
"""
    assert len(_restatements(ast.parse(code))) == 10

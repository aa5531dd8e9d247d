"""The compile notice: one line, only when a kernel of the package really compiles."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import textwrap

import pytest
from numba import njit

from bigfoot_gym import _compile_notice


@pytest.fixture
def notice(monkeypatch):
    """A fresh listener writing to a buffer (the suite's environment turns the notice off)."""
    monkeypatch.setenv(_compile_notice.ENV_VAR, "1")
    _compile_notice.uninstall()
    out = io.StringIO()
    assert _compile_notice.install(stream=out)
    yield out
    _compile_notice.uninstall()


def _kernel(module: str):
    def f(x):
        return x + 1.0

    f.__module__ = module
    return njit(f)


def test_message_names_the_estimate(monkeypatch):
    m = _compile_notice.message("bigfoot_gym.sim.hybrid.advance")
    seconds = _compile_notice.COMPILE_SECONDS["bigfoot_gym.sim.hybrid.advance"]
    assert m == f"compiling the simulator, once, about {seconds:.0f} s"
    monkeypatch.setattr(_compile_notice, "core_cached", lambda: True)
    assert f"about {_compile_notice.DEFAULT_SECONDS:.0f} s" in _compile_notice.message("x.y")
    monkeypatch.setattr(_compile_notice, "core_cached", lambda: False)  # the core follows
    assert _compile_notice.message("x.y") == m


def test_the_core_cache_is_found_where_numba_keeps_it(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not _compile_notice.core_cached()
    (tmp_path / "a" / "b").mkdir(parents=True)
    (tmp_path / "a" / "b" / "hybrid.advance-176.py311.nbi").write_text("")
    assert _compile_notice.core_cached()


def test_prints_once_at_the_first_compilation_of_a_package_kernel(notice):
    _kernel("tests.elsewhere")(1.0)  # not the package's: nothing
    assert notice.getvalue() == ""
    first = _kernel("bigfoot_gym.fake")
    first(1.0)
    assert notice.getvalue().splitlines() == [_compile_notice.message("bigfoot_gym.fake.f")]
    first(2.0)  # already compiled
    _kernel("bigfoot_gym.fake")(1.0)  # compiles, but the notice has been given
    assert len(notice.getvalue().splitlines()) == 1
    assert not _compile_notice.install()  # already printed: nothing left waiting


def test_disabled_by_the_environment(monkeypatch):
    _compile_notice.uninstall()
    monkeypatch.setenv(_compile_notice.ENV_VAR, "0")
    assert not _compile_notice.enabled()
    assert not _compile_notice.install(stream=io.StringIO())


_PROBE = """
import sys
from bigfoot_gym import _compile_notice
_compile_notice.install(prefix="probe_kernels.")
import probe_kernels
probe_kernels.twice(1.0)
"""


def test_silent_when_the_kernels_load_from_the_cache(tmp_path):
    """First run with an empty cache: one notice; second run, loading from the cache: none."""
    (tmp_path / "probe_kernels.py").write_text(
        textwrap.dedent(
            """
            from numba import njit

            @njit(cache=True)
            def twice(x):
                return 2.0 * x
            """
        )
    )
    env = {
        **os.environ,
        _compile_notice.ENV_VAR: "1",
        "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
        "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path]),
    }
    runs = [
        subprocess.run(
            [sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, check=True
        )
        for _ in range(2)
    ]
    # with an empty cache the integrator is not cached: the notice gives the core's estimate
    assert runs[0].stderr.splitlines() == [_compile_notice.message(_compile_notice.CORE)]
    assert runs[1].stderr == ""

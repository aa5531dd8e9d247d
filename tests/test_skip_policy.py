"""The skip policy of ``tests/conftest.py``: under CI, only documented platform skips skip."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest_plugins = ["pytester"]

CONFTEST = Path(__file__).with_name("conftest.py")
# the inner runs need no hypothesis (its plugin takes seconds to start a session)
INNER = ("-p", "no:hypothesispytest")

TESTS = """
import sys

import pytest


def test_runs():
    pass


def test_plain_skip():
    pytest.skip("not today")


@pytest.mark.skipif(True, reason="a condition")
def test_skipif():
    pass


def test_importorskip():
    pytest.importorskip("a_module_that_does_not_exist")


@pytest.mark.platform_skip(True, reason="not on this platform")
def test_platform_skip_applies():
    pass


@pytest.mark.platform_skip(False, reason="only elsewhere")
def test_platform_skip_does_not_apply():
    pass


@pytest.mark.xfail(reason="known")
def test_xfail():
    assert False
"""


@pytest.fixture
def suite(pytester):
    pytester.makeconftest(CONFTEST.read_text())
    pytester.makepyfile(test_suite=TESTS)
    return pytester


def test_under_ci_every_skip_but_a_platform_skip_fails(suite, monkeypatch):
    monkeypatch.setenv("CI", "true")
    result = suite.runpytest("-ra", *INNER)
    # a skip in a test's body fails the test; one at setup (skipif) is an error at setup
    result.assert_outcomes(passed=2, failed=2, errors=1, skipped=1, xfailed=1)
    assert result.ret == pytest.ExitCode.TESTS_FAILED
    for line in (
        "FAILED test_suite.py::test_plain_skip - skipped under CI (test_suite.py:12: *not today)*",
        "FAILED test_suite.py::test_importorskip*a_module_that_does_not_exist*",
        "ERROR test_suite.py::test_skipif - skipped under CI (*: a condition)*",
        "SKIPPED * test_suite.py:*: platform skip: not on this platform",
    ):
        result.stdout.fnmatch_lines([line])
    assert "2 failed, 2 passed, 1 skipped, 1 xfailed, 1 error" in result.stdout.lines[-1]


def test_outside_ci_skips_skip(suite, monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    result = suite.runpytest(*INNER)
    result.assert_outcomes(passed=2, skipped=4, xfailed=1)
    assert result.ret == pytest.ExitCode.OK


@pytest.mark.parametrize("value", ["false", "0", ""])
def test_ci_not_true_keeps_skips(suite, monkeypatch, value):
    monkeypatch.setenv("CI", value)
    suite.runpytest(*INNER).assert_outcomes(passed=2, skipped=4, xfailed=1)


def test_under_ci_a_module_skipped_at_collection_fails(pytester, monkeypatch):
    monkeypatch.setenv("CI", "true")
    pytester.makeconftest(CONFTEST.read_text())
    pytester.makepyfile(
        test_gone='import pytest\npytest.importorskip("a_module_that_does_not_exist")\n',
        test_here="def test_runs():\n    pass\n",
    )
    result = pytester.runpytest(*INNER)
    result.assert_outcomes(errors=1)
    assert result.ret != pytest.ExitCode.OK
    result.stdout.fnmatch_lines(["*skipped under CI (*a_module_that_does_not_exist*"])


def test_a_platform_skip_needs_its_condition_and_reason(pytester, monkeypatch):
    monkeypatch.setenv("CI", "true")
    pytester.makeconftest(CONFTEST.read_text())
    pytester.makepyfile(
        "import pytest\n\n@pytest.mark.platform_skip(True)\ndef test_bare():\n    pass\n"
    )
    result = pytester.runpytest(*INNER)
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(["*test_bare: use @pytest.mark.platform_skip(condition, reason=*"])


def test_under_ci_skips_fail_in_xdist_workers(suite, monkeypatch):
    monkeypatch.setenv("CI", "true")
    result = suite.runpytest_subprocess("-n", "2", "-p", "xdist", *INNER)
    result.assert_outcomes(passed=2, failed=2, errors=1, skipped=1, xfailed=1)
    assert result.ret == pytest.ExitCode.TESTS_FAILED

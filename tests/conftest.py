"""Test-wide settings and the skip policy.

Under CI (the environment variable ``CI`` set to ``true``, ``1`` or ``yes``) every skipped test
fails: the CI installs every optional dependency, so a skip means a test that did not run. The
one exception is a documented platform skip, a test marked
``@pytest.mark.platform_skip(condition, reason="...")``: it is skipped, under CI too, when
``condition`` is true (the platform lacks what it tests), and runs otherwise. A module skipped
at collection (a module-level ``pytest.importorskip`` or ``pytest.skip``) fails under CI as
well. Expected failures (``xfail``) are not skips and keep their outcome. ``CI=true python -m
pytest`` applies the policy locally.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

# No compile notice in the tests' output (set before any test module imports the kernels; the
# subprocesses of the tests inherit it). tests/test_compile_notice.py turns it on where needed.
os.environ["BIGFOOT_COMPILE_NOTICE"] = "0"

PLATFORM_SKIP = "platform_skip"
"""Name of the marker of a documented platform skip."""


def skips_fail() -> bool:
    """Whether skipped tests fail in this run.

    Returns:
        True under CI: the environment variable ``CI`` is ``true``, ``1`` or ``yes``.
    """
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def pytest_configure(config: pytest.Config) -> None:
    """Registers the ``platform_skip`` marker.

    Args:
        config: The pytest configuration.
    """
    config.addinivalue_line(
        "markers",
        f"{PLATFORM_SKIP}(condition, *, reason): documented platform skip; skips the test, under "
        "CI too, when condition is true",
    )


def _platform_skip_reason(item: pytest.Item) -> str | None:
    """The reason of the item's platform skip when its condition holds.

    Args:
        item: A collected test.

    Returns:
        The marker's reason when the item is marked ``platform_skip`` with a true condition,
        else None.

    Raises:
        pytest.UsageError: The marker lacks its condition or its reason.
    """
    mark = item.get_closest_marker(PLATFORM_SKIP)
    if mark is None:
        return None
    reason = mark.kwargs.get("reason")
    if len(mark.args) != 1 or not isinstance(reason, str) or not reason:
        raise pytest.UsageError(
            f"{item.nodeid}: use @pytest.mark.{PLATFORM_SKIP}(condition, reason='...')"
        )
    return reason if mark.args[0] else None


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Marks the tests whose platform skip applies to be skipped.

    Args:
        items: The collected tests.
    """
    for item in items:
        reason = _platform_skip_reason(item)
        if reason is not None:
            item.add_marker(pytest.mark.skip(reason=f"platform skip: {reason}"))


def _skip_location_and_reason(
    report: pytest.TestReport | pytest.CollectReport, rootpath: Path
) -> str:
    """``path:line: reason`` of a skip report, as pytest's short summary prints it.

    Args:
        report: A skipped test or collection report.
        rootpath: The run's root folder, which the path is given relative to when inside it.

    Returns:
        The location and the reason of the skip.
    """
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        path, lineno, reason = longrepr
        try:
            path = Path(path).resolve().relative_to(rootpath.resolve())
        except ValueError:
            pass
        return f"{path}:{lineno + 1}: {reason}"
    return str(longrepr)


def _fail_skip(report: pytest.TestReport | pytest.CollectReport, rootpath: Path) -> None:
    """Turns a skip report into a failure that names the skip.

    Args:
        report: A skipped test or collection report, changed in place.
        rootpath: The run's root folder.
    """
    where = _skip_location_and_reason(report, rootpath)
    report.longrepr = (
        f"skipped under CI ({where}); under CI only tests marked "
        f"@pytest.mark.{PLATFORM_SKIP}(condition, reason=...) may skip"
    )
    report.outcome = "failed"


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    """Under CI, fails a skipped test unless its platform skip applies.

    Args:
        item: The test.
        call: The phase (setup, call or teardown) that the report is for.

    Returns:
        The phase's report, a failure in place of a disallowed skip.
    """
    report = yield
    if (
        report.skipped
        and not hasattr(report, "wasxfail")
        and skips_fail()
        and _platform_skip_reason(item) is None
    ):
        _fail_skip(report, item.config.rootpath)
    return report


@pytest.hookimpl(wrapper=True)
def pytest_make_collect_report(collector: pytest.Collector):
    """Under CI, fails a module skipped at collection.

    Args:
        collector: The collector (a module, a class, a folder).

    Returns:
        The collection report, a failure in place of a skip.
    """
    report = yield
    if report.skipped and skips_fail():
        _fail_skip(report, collector.config.rootpath)
    return report


@pytest.fixture(autouse=True, scope="session")
def _sb3_default_logs_in_a_temporary_folder(tmp_path_factory):
    """SB3 writes a ``SB3-<date>`` folder under the system's temp dir for every ``learn()``
    without a logger of its own; keep the tests' ones (subprocesses included) in pytest's."""
    old = os.environ.get("SB3_LOGDIR")
    os.environ["SB3_LOGDIR"] = str(tmp_path_factory.mktemp("sb3_logs"))
    yield
    if old is None:
        os.environ.pop("SB3_LOGDIR", None)
    else:
        os.environ["SB3_LOGDIR"] = old

"""Test-wide settings."""

from __future__ import annotations

import os

import pytest

# No compile notice in the tests' output (set before any test module imports the kernels; the
# subprocesses of the tests inherit it). tests/test_compile_notice.py turns it on where needed.
os.environ["BIGFOOT_COMPILE_NOTICE"] = "0"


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

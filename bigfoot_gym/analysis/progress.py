"""A progress bar on stderr for long runs (sweeps, calibration, the reproduction study).

tqdm when it is installed and stderr is a terminal; otherwise a silent stand-in, so that logs and
``--json`` output stay clean.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager


class _Bar:
    """The minimal interface the commands use: update_to(n, **postfix)."""

    def __init__(self, bar=None):
        self._bar = bar

    def update_to(self, n: int, **postfix) -> None:
        """Set the count to ``n`` and show ``postfix`` beside it."""
        if self._bar is None:
            return
        self._bar.update(n - self._bar.n)
        if postfix:
            self._bar.set_postfix(postfix, refresh=False)


@contextmanager
def progress_bar(total: int, desc: str, disable: bool = False):
    """Yield a bar with ``update_to``; silent when disabled, without a terminal or without tqdm."""
    bar = None
    if not disable and sys.stderr.isatty():
        try:
            from tqdm import tqdm
        except ImportError:  # pragma: no cover - tqdm is a dependency
            tqdm = None
        if tqdm is not None:
            bar = tqdm(total=total, desc=desc, file=sys.stderr, leave=False)
    try:
        yield _Bar(bar)
    finally:
        if bar is not None:
            bar.close()

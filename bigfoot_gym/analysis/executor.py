"""One interface for running many independent simulations: local processes or a Ray cluster.

Sweeps (`bigfoot sweep`), the reproduction study's grid and the calibration map a picklable
function over a list of picklable tasks. `make_executor` gives

- ``"local"`` (default): a `concurrent.futures.ProcessPoolExecutor` with ``jobs`` workers (all
  cores by default), or the calling process itself for one job;
- ``"ray"``: Ray tasks, on a running cluster at ``address`` (``"auto"`` or ``"ray://host:10001"``)
  or on a local instance that Ray starts when no address is given. Ray is an optional extra
  (``pip install "bigfoot-gym[ray]"``).

Both give the same results for the same tasks: the functions are deterministic and each task
is run once, whatever the worker.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

EXECUTORS = ("local", "ray")


class _Executor:
    """What both executors share: `map` on top of their ``imap_unordered``."""

    jobs: int

    def imap_unordered(
        self, fn: Callable[[Any], Any], items: Iterable[Any]
    ) -> Iterator[tuple[int, Any]]:  # pragma: no cover - overridden
        """Yield (index, fn(item)) as results finish."""
        raise NotImplementedError

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> list:
        """Apply fn to every item; the results in the items' order."""
        items = list(items)
        out: list = [None] * len(items)
        for i, r in self.imap_unordered(fn, items):
            out[i] = r
        return out


class LocalExecutor(_Executor):
    """Worker processes on this machine (or inline for ``jobs == 1``)."""

    def __init__(self, jobs: int | None = None):
        """Use ``jobs`` processes (default: all cores)."""
        jobs = jobs if jobs is not None else (os.cpu_count() or 1)
        if jobs < 1:
            raise ValueError(f"jobs = {jobs} must be >= 1")
        self.jobs = jobs

    def imap_unordered(
        self, fn: Callable[[Any], Any], items: Iterable[Any]
    ) -> Iterator[tuple[int, Any]]:
        """Yield (index, fn(item)) as results finish."""
        items = list(items)
        if self.jobs == 1 or len(items) <= 1:
            for i, x in enumerate(items):
                yield i, fn(x)
            return
        with ProcessPoolExecutor(max_workers=min(self.jobs, len(items))) as pool:
            futures = {pool.submit(fn, x): i for i, x in enumerate(items)}
            for fut in as_completed(futures):
                yield futures[fut], fut.result()

    def describe(self) -> str:
        """One line for logs and reports."""
        return f"local, {self.jobs} process(es)"


class RayExecutor(_Executor):
    """Ray tasks on a cluster (``address``) or on a local Ray instance."""

    def __init__(self, address: str | None = None, jobs: int | None = None):
        """Connect to (or start) Ray; ``jobs`` caps the CPUs of a local instance."""
        try:
            import ray
        except ImportError:
            raise ValueError(
                "the ray executor needs Ray: pip install 'bigfoot-gym[ray]' (or pip install ray)"
            ) from None
        if jobs is not None and jobs < 1:
            raise ValueError(f"jobs = {jobs} must be >= 1")
        self._ray = ray
        self.address = address
        if not ray.is_initialized():
            kw: dict[str, Any] = {"ignore_reinit_error": True, "log_to_driver": False}
            if address:
                kw["address"] = address
            elif jobs is not None:
                kw["num_cpus"] = jobs
            try:
                ray.init(**kw)
            except ConnectionError as err:
                raise ValueError(
                    f"cannot connect to the Ray cluster at {address!r}: {err}"
                ) from None
        self.jobs = int(ray.cluster_resources().get("CPU", 1))

    def imap_unordered(
        self, fn: Callable[[Any], Any], items: Iterable[Any]
    ) -> Iterator[tuple[int, Any]]:
        """Yield (index, fn(item)) as Ray tasks finish."""
        ray = self._ray
        remote = ray.remote(fn)
        refs = {remote.remote(x): i for i, x in enumerate(items)}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield refs[ref], ray.get(ref)

    def describe(self) -> str:
        """One line for logs and reports."""
        where = self.address or "a local Ray instance"
        return f"ray at {where}, {self.jobs} CPU(s)"


def make_executor(kind: str = "local", jobs: int | None = None, address: str | None = None):
    """The executor called ``kind`` ("local" or "ray")."""
    if kind == "local":
        if address is not None:
            raise ValueError("--address is only for the ray executor")
        return LocalExecutor(jobs)
    if kind == "ray":
        return RayExecutor(address, jobs)
    raise ValueError(f"executor = {kind!r} must be one of {', '.join(EXECUTORS)}")


def add_executor_options(parser) -> None:
    """The ``--jobs``, ``--executor`` and ``--address`` options of the batch commands."""
    parser.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help="worker processes of the local executor, or CPUs of a local Ray instance "
        "(default: all cores)",
    )
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="where the simulations run: local processes, or Ray (default: %(default)s)",
    )
    parser.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="Ray cluster address (e.g. auto or ray://head:10001); default: start Ray locally",
    )


def from_args(args):
    """The executor asked for by parsed `add_executor_options` options."""
    return make_executor(
        getattr(args, "executor", "local"),
        getattr(args, "jobs", None),
        getattr(args, "address", None),
    )

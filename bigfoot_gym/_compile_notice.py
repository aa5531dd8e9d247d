"""A one-line notice on stderr when numba compiles the simulator's kernels.

The kernels are compiled on first use and kept in numba's on-disk cache (``__pycache__`` next
to the sources, or ``NUMBA_CACHE_DIR``), so only the first run after an install or an upgrade
compiles them, for tens of seconds. `install` listens to numba's compile events: when one of
the package's kernels starts compiling (a cache miss; loading from the cache sends no event),
it prints

    compiling the simulator, once, about N s

to stderr, at most once per process. ``N`` is `COMPILE_SECONDS` of the kernel that starts the
compilation (the entry point: what the caller called), measured with an empty cache by
``python -m benchmarks.cold_start``. Importing ``bigfoot_gym._generated`` installs it;
``BIGFOOT_COMPILE_NOTICE=0`` in the environment silences it (the test suite sets it).
"""

from __future__ import annotations

import os
import sys
import threading
from pathlib import Path
from typing import TextIO

#: Empty-cache compile time (s) of the kernels behind an entry point, on the standard machine
#: of ``docs/PERFORMANCE.md``; any other kernel of the package counts `DEFAULT_SECONDS`.
COMPILE_SECONDS = {
    "bigfoot_gym.sim.hybrid.advance": 125.0,
    "bigfoot_gym.envs._kernels.env_step": 7.0,
}
DEFAULT_SECONDS = 5.0
ENV_VAR = "BIGFOOT_COMPILE_NOTICE"
PACKAGE = "bigfoot_gym."

_lock = threading.Lock()
_listener = None


#: The kernel whose compilation dominates (the integrator with the generated dynamics).
CORE = "bigfoot_gym.sim.hybrid.advance"


def core_cached() -> bool:
    """Whether numba's cache holds the compiled integrator (`CORE`)."""
    root = os.environ.get("NUMBA_CACHE_DIR")
    if root:
        return any(Path(root).rglob("hybrid.advance-*.nbi"))
    return any((Path(__file__).parent / "sim" / "__pycache__").glob("hybrid.advance-*.nbi"))


def message(name: str) -> str:
    """The notice for a compilation that starts at the kernel ``name`` (module.qualname).

    Whatever kernel compiles first, the integrator follows when it is not cached yet, so the
    estimate is then the integrator's.
    """
    if name != CORE and not core_cached():
        name = CORE
    seconds = COMPILE_SECONDS.get(name, DEFAULT_SECONDS)
    return f"compiling the simulator, once, about {seconds:.0f} s"


def enabled() -> bool:
    """False when ``BIGFOOT_COMPILE_NOTICE`` is 0, "false", "no" or "off" (any case)."""
    return os.environ.get(ENV_VAR, "1").strip().lower() not in ("0", "false", "no", "off")


def _kernel_name(ev) -> str:
    """module.qualname of the function that a numba compile event is about."""
    data = ev.data if isinstance(ev.data, dict) else {}
    func = getattr(data.get("dispatcher"), "py_func", None)
    return f"{getattr(func, '__module__', '')}.{getattr(func, '__qualname__', '')}"


def install(stream: TextIO | None = None, prefix: str = PACKAGE) -> bool:
    """Print the notice when the first kernel under ``prefix`` starts compiling in this process.

    Args:
        stream: where to write (default: ``sys.stderr`` at the time of the notice).
        prefix: the modules whose kernels count (module.qualname prefix).

    Returns:
        True if a listener is waiting (installed now or by an earlier call), False when the
        notice is disabled or has already been printed. The listener stays registered, inert,
        after it has printed.
    """
    global _listener
    if not enabled():
        return False
    from numba.core import event

    with _lock:
        if _listener is not None:
            return _listener.waiting

        class _Notice(event.Listener):
            waiting = True

            def on_start(self, ev):
                if not self.waiting:
                    return
                name = _kernel_name(ev)
                if not name.startswith(prefix):
                    return
                self.waiting = False
                print(message(name), file=stream if stream is not None else sys.stderr, flush=True)

            def on_end(self, ev):
                pass

        _listener = _Notice()
        event.register("numba:compile", _listener)
        return True


def uninstall() -> None:
    """Remove the listener, whether or not it has printed; `install` then starts afresh."""
    global _listener
    from numba.core import event

    with _lock:
        if _listener is not None:
            event.unregister("numba:compile", _listener)
            _listener = None

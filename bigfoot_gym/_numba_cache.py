"""Keeping numba's on-disk cache consistent with the package's kernel sources.

numba stamps a cached function with its own source file only: a kernel whose callee lives in
another file (the generated dynamics, the integrator's pieces, the step kernels) would keep
running stale machine code after that callee changed. `check` hashes every source that holds
compiled kernels and, when the hash differs from the one recorded beside the cache, removes
the cached kernels of those folders, so that they are compiled afresh.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_ROOT = Path(__file__).resolve().parent
#: The folders whose modules hold numba kernels that call each other.
KERNEL_DIRS = ("_generated", "model", "sim", "actuation", "envs")
#: Modules of those folders that no kernel reads: the scipy reference backend (plain numpy,
#: imported by no kernel module); editing it leaves the compiled kernels valid.
NOT_KERNEL_SOURCES = ("sim/reference.py",)
_STAMP = "bigfoot_kernels.stamp"


def sources_hash() -> str:
    """SHA-256 of the Python sources of `KERNEL_DIRS` (names and contents).

    `NOT_KERNEL_SOURCES` are left out.
    """
    h = hashlib.sha256()
    for d in KERNEL_DIRS:
        for path in sorted((_ROOT / d).glob("*.py")):
            if f"{d}/{path.name}" in NOT_KERNEL_SOURCES:
                continue
            h.update(f"{d}/{path.name}\0".encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def check() -> bool:
    """Remove the cached kernels if the sources changed since they were cached.

    Returns:
        True when a cache was found stale and removed. With ``NUMBA_CACHE_DIR`` set the cache
        lives elsewhere and is left alone (False). A read-only install is left alone too.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return False
    stamp = _ROOT / "sim" / "__pycache__" / _STAMP
    digest = sources_hash()
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    removed = False
    try:
        for d in KERNEL_DIRS:
            cache = _ROOT / d / "__pycache__"
            for path in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
                path.unlink(missing_ok=True)
                removed = True
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:
        return False
    return removed

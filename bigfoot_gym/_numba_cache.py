"""Keeping numba's on-disk cache consistent with the package's kernel sources.

numba stamps a cached function with its own source file only: a kernel whose callee lives in
another file (the generated dynamics, the integrator's pieces, the step kernels) would keep
running stale machine code after that callee changed. `check` hashes every source the kernels
are built from (`kernel_sources`: the modules with kernels and what they import) and, when the
hash differs from the one recorded beside the cache, removes the cached kernels of those
folders, so that they are compiled afresh.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

_ROOT = Path(__file__).resolve().parent
#: The folders whose modules hold numba kernels that call each other.
KERNEL_DIRS = ("_generated", "model", "sim", "actuation", "envs")
_STAMP = "bigfoot_kernels.stamp"
#: ``from bigfoot_gym.X import a, b`` (also in parentheses over lines) and ``import
#: bigfoot_gym.X``, anywhere in a module (imports inside functions count too).
_IMPORT = re.compile(
    r"^[ \t]*(?:from[ \t]+bigfoot_gym\.([\w.]+)[ \t]+import[ \t]+(\([^)]*\)|[^\n]+)"
    r"|import[ \t]+bigfoot_gym\.([\w.]+))",
    re.M,
)
_KERNEL_MARK = re.compile(r"@(?:numba\.)?(?:njit|cfunc|jit)\b")


def _imported(text: str) -> set[str]:
    """The package files (``dir/name.py``) a module's text imports, as candidates."""
    out = set()
    for m in _IMPORT.finditer(text):
        mod = (m.group(1) or m.group(3)).replace(".", "/")
        out |= {f"{mod}.py", f"{mod}/__init__.py"}
        for name in re.findall(r"\w+", (m.group(2) or "").split("#")[0]):
            out.add(f"{mod}/{name}.py")
    return out


def kernel_sources() -> list[str]:
    """The sources the compiled kernels are built from (``dir/name.py``, sorted).

    Every module of `KERNEL_DIRS` that holds a kernel (an ``@njit`` or ``@cfunc``), and every
    module of the package that one of those imports, transitively: a kernel compiles in the
    constants and functions of what it imports. A module outside that set (the scipy
    reference, say) can change without making a cached kernel stale.
    """
    texts = {
        f"{d}/{path.name}": path.read_text(encoding="utf-8")
        for d in KERNEL_DIRS
        for path in sorted((_ROOT / d).glob("*.py"))
    }
    todo = [k for k, t in texts.items() if _KERNEL_MARK.search(t)]
    seen: set[str] = set()
    while todo:
        k = todo.pop()
        if k in seen:
            continue
        seen.add(k)
        todo.extend(m for m in _imported(texts[k]) if m in texts and m not in seen)
    return sorted(seen)


def sources_hash() -> str:
    """SHA-256 of `kernel_sources` (names and contents)."""
    h = hashlib.sha256()
    for rel in kernel_sources():
        h.update(f"{rel}\0".encode())
        h.update((_ROOT / rel).read_bytes())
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

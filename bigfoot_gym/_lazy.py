"""Lazily imported package attributes (PEP 562)."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any


def lazy_attributes(
    namespace: dict[str, Any], table: dict[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """A package's ``__getattr__`` and ``__dir__`` for names imported on first access.

    Args:
        namespace: the package's ``globals()``; a name, once imported, is cached there.
        table: public name -> the module that defines it.
    """

    def __getattr__(name: str) -> Any:
        if name in table:
            value = getattr(importlib.import_module(table[name]), name)
            namespace[name] = value
            return value
        raise AttributeError(f"module {namespace['__name__']!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(table))

    __getattr__.__doc__ = "Import the public names on first access."
    __dir__.__doc__ = "List the module's names, including the lazily imported ones."
    return __getattr__, __dir__

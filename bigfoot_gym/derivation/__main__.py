"""Regenerate ``bigfoot_gym/_generated/kernels.py`` from the sympy derivation."""

import time

from bigfoot_gym.derivation.codegen import GENERATED, generate


def main() -> None:
    """Derive, generate and report."""
    t0 = time.perf_counter()
    text = generate()
    print(f"wrote {GENERATED} ({len(text.splitlines())} lines) in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()

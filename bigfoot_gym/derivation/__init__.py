"""Symbolic derivation of the Big Foot model and generation of its numba kernels.

``python -m bigfoot_gym.derivation`` re-derives the model and rewrites
``bigfoot_gym/_generated/kernels.py``. Needs sympy (the ``derive`` extra).
"""

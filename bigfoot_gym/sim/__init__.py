"""The numba hybrid simulator (`core`) and its Python driver (`simulate`)."""

"""Speed benchmarks, run on demand: ``python -m benchmarks`` (not part of the test suite)."""

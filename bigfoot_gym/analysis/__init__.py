"""Analysis: Poincaré map, fixed points, Floquet multipliers, gait classification, metrics."""

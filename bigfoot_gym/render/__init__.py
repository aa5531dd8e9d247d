"""Drawing the robot and its path (matplotlib, imported lazily)."""

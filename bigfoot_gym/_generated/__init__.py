"""Generated code (do not edit); see bigfoot_gym.derivation."""

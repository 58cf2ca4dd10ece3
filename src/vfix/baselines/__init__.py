"""vfix.baselines."""

"""vfix.scenarios."""

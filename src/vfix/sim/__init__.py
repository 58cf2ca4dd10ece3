"""vfix.sim."""

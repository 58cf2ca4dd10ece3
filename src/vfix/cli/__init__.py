"""vfix.cli."""

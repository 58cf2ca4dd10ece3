"""vfix.report."""

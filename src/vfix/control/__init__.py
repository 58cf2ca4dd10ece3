"""vfix.control."""

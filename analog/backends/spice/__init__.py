"""spice layer."""

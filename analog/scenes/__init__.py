"""scenes layer."""

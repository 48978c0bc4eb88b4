"""ode layer."""

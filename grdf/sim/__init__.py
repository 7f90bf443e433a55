"""grdf.sim package."""

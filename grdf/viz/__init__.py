"""grdf.viz package."""

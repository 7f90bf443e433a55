"""grdf.eval package."""

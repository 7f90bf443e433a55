"""grdf.rl package."""

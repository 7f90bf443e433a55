"""grdf.baselines package."""

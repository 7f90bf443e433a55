"""Benchmarks behind ``grdf bench`` and the scripts under ``benchmarks/``."""

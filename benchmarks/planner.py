"""Lattice planner time per call (see grdf/bench/planner.py); same as ``grdf bench planner``."""

from grdf.bench.planner import main

if __name__ == "__main__":
    main()

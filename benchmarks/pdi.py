"""PDI solvers: Dijkstra vs the 0-1 programme (see grdf/bench/pdi.py); same as ``grdf bench pdi``."""

from grdf.bench.pdi import main

if __name__ == "__main__":
    main()

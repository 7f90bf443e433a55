"""grdf's simulator vs highway-env (see grdf/bench/sim.py); same as ``grdf bench sim``."""

from grdf.bench.sim import main

if __name__ == "__main__":
    main()

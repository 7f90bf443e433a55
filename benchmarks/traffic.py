"""Traffic calibration (see grdf/bench/traffic.py); same as ``grdf bench traffic``."""

from grdf.bench.traffic import main

if __name__ == "__main__":
    main()

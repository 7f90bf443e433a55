"""``python -m grdf.bench NAME [ARGS]``: run one benchmark (see grdf.bench.BENCHMARKS)."""

from __future__ import annotations

import sys

from grdf.bench import BENCHMARKS, run

if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in BENCHMARKS:
        print(f"usage: python -m grdf.bench {{{','.join(BENCHMARKS)}}} [args]", file=sys.stderr)
        sys.exit(2)
    run(sys.argv[1], sys.argv[2:])

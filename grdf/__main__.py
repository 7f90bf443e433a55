"""``python -m grdf``: the ``grdf`` command (:mod:`grdf.cli`)."""

from grdf.cli import main

raise SystemExit(main())

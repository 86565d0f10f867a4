"""``python -m cartpend_ocp``: the same as the ``cartpend-ocp`` command."""

from cartpend_ocp.cli import main

raise SystemExit(main())

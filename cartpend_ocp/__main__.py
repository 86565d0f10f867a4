"""``python -m cartpend_ocp``: the same as the ``cartpend-ocp`` command."""

from cartpend_ocp.cli.main import main

raise SystemExit(main())

"""``python -m crh_opt`` runs the ``crh-opt`` command line."""

from crh_opt.cli import main

raise SystemExit(main())

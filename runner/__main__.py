"""``python -m runner`` = ``cpg``."""

from runner.cli import main

raise SystemExit(main())

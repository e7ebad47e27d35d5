"""Run the command-line interface: ``python -m tetherdeploy``."""

from tetherdeploy.cli import main

raise SystemExit(main())

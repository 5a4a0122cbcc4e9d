"""`python -m certificates`: the `cdmp` command line, where no script is installed."""

import sys

from certificates.cli import main

sys.exit(main())

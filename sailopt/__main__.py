"""``python -m sailopt``: the command line (same as the ``sailopt`` script)."""

import sys

from sailopt.cli import main

sys.exit(main())

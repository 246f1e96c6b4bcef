"""``python -m flexhdp``: the same command line as ``flexhdp`` (see :mod:`flexhdp.cli`)."""

import sys

from flexhdp.cli import main

sys.exit(main())

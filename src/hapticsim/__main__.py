"""``python -m hapticsim``: the command line (:mod:`hapticsim.cli`)."""

import sys

from .cli import main

sys.exit(main())

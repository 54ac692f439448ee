"""``python -m stewart``: the same command line as ``stewart``."""

import sys

from stewart.cli import main

sys.exit(main())

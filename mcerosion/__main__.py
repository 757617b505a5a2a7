"""``python -m mcerosion``: the same as the ``mcerosion`` command."""

import sys

from .cli import main

sys.exit(main())

"""``python -m ctrkit.cli``: the same as the ``ctrkit`` command."""

import sys

from .main import main

sys.exit(main())

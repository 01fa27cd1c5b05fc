"""``python -m ctrkit``: the same as the ``ctrkit`` command."""

import sys

from .cli.main import main

sys.exit(main())

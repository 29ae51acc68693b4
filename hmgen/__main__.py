"""``python -m hmgen``: the same as the ``hmgen`` command."""

import sys

from .cli import main

sys.exit(main())

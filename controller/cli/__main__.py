"""``python -m servotween.controller.cli``: the same as the ``servotween`` console script."""

import sys

from .main import console

sys.exit(console())

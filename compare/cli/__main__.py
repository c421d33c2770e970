"""``python -m compare.cli``: the ``biped`` command."""

import sys

from . import main

sys.exit(main())

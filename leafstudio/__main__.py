"""``python -m leafstudio``: the same as the ``leafstudio`` command."""

import sys

from leafstudio.cli import main

sys.exit(main())

"""``python -m leafstudio``: the same as the ``leafstudio`` command."""

import sys

from leafstudio.cli import main

__all__: list[str] = []

if __name__ == "__main__":
    sys.exit(main())

"""``python -m exo_pin``: the ``exo-pin`` command."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())

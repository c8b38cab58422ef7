"""``python -m rehabkit``: the command line (:func:`rehabkit.cli.main.main`)."""

import sys

from rehabkit.cli.main import main

if __name__ == "__main__":
    sys.exit(main())

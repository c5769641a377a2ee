"""``python -m fvsafc``: the same as the ``fvsafc`` command.

The package's entry point sits above every layer, the CLI included, so it alone of the
modules outside :mod:`fvsafc.cli` may import it.
"""

import sys

from fvsafc.cli import main

if __name__ == "__main__":
    sys.exit(main())

"""``python -m fvsafc.cli``: the same as the ``fvsafc`` command."""

import sys

from fvsafc.cli import main

sys.exit(main())

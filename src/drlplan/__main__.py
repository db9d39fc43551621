"""``python -m drlplan``: the same as the ``drlplan`` console script."""

import sys

from drlplan.cli import main

sys.exit(main())

"""``python -m studies.learning``: see :mod:`studies.learning`."""

import sys

from .run import main

sys.exit(main())

"""``python -m studies.learning``: see :mod:`studies.learning`."""

import sys

from .run import main

if __name__ == "__main__":  # not in the spawned worker processes, which import this module
    sys.exit(main())

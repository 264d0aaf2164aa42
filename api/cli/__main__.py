"""``python -m hexcot.api.cli ...``: the same as the ``hexcot`` console script."""

import sys

from hexcot.api.cli import main

sys.exit(main())

"""``python -m compare.work_precision``: the study's command line (``cli.main``)."""

import sys

from .cli import main

sys.exit(main())

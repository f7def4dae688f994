"""``python -m blockcopy``: the ``blockcopy`` command."""

import sys

from blockcopy.cli import main

sys.exit(main())

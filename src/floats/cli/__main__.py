"""``python -m floats.cli``: the same as the ``floats`` command."""

import sys

from floats.cli import main

sys.exit(main())

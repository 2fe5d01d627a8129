"""``python -m floats.cli``: the same as the ``floats`` command."""

import sys

from floats.cli import console_main

sys.exit(console_main())

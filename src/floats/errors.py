"""The one exception type for bad input anywhere in floats.

Library code raises :class:`FloatsError` with a one-line message that names the field, option or
file at fault (``"course: unknown course 'single-7' (known: single-0, ...)"``). The CLI prints it
as ``floats <command>: error: <message>`` and exits with code 2; it never shows a traceback for it.
"""


class FloatsError(ValueError):
    """Bad input: a config, a file, an argument. The message is one line naming what is wrong."""

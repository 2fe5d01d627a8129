"""The live view: a page in the browser showing served runs as they sail, and stored runs replayed.

``floats serve --view`` attaches a :class:`ViewServer` to the running server through a
:class:`SimBoatSource`; ``floats view RUN`` serves a replay (:mod:`floats.view.replay`) or
writes it as one standalone HTML file. Standard library only; details in ``docs/view.md``.
"""

from __future__ import annotations

from .live import SimBoatSource, boat_dict, course_dict
from .server import DEFAULT_PORT, ViewServer, page_html

__all__ = ["DEFAULT_PORT", "SimBoatSource", "ViewServer", "boat_dict", "course_dict",
           "page_html"]

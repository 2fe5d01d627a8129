"""floats.protocol: Tracksail's TCP protocol, both ways.

* :mod:`~floats.protocol.commands`: the commands, replies, error strings and robot conventions
  (pure functions over a :class:`~floats.protocol.commands.BoatLink`);
* :mod:`~floats.protocol.framing`: request terminators (NUL, ``\\n``, ``\\r\\n`` or none);
* :mod:`~floats.protocol.server`: the multi-client TCP server and :func:`serve` (``floats serve``);
* :mod:`~floats.protocol.simboat`: one simulated boat stepped in (scaled) wall-clock time;
* :mod:`~floats.protocol.client`: the lock-step client and :func:`run_control`
  (``floats control``).

``docs/protocol.md`` is the reference.
"""

from .client import ControlConfig, ControlResult, ProtocolError, TracksailClient, run_control
from .commands import ERR_COMMAND, ERR_MODE, ERR_RANGE, OK, BoatLink, BoatState, respond
from .server import TracksailServer, serve
from .simboat import ServeConfig, SimBoat

__all__ = [
    "ControlConfig", "ControlResult", "ProtocolError", "TracksailClient", "run_control",
    "ERR_COMMAND", "ERR_MODE", "ERR_RANGE", "OK", "BoatLink", "BoatState", "respond",
    "TracksailServer", "serve", "ServeConfig", "SimBoat",
]

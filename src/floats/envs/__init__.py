"""floats.envs: the sailing task as a Gymnasium environment (optional extra ``gym``).

``SailingEnv`` (one boat) and ``SailingVectorEnv`` (many boats on one batch World), registered
as ``floats/Sailing-v0``::

    import gymnasium as gym
    import floats.envs  # registers floats/Sailing-v0

    env = gym.make("floats/Sailing-v0", course="double-50", wind="G")
    envs = gym.make_vec("floats/Sailing-v0", num_envs=64)  # the batch-World vector env

See docs/gym.md for the observation, action, reward, options and rendering. Only this package
imports gymnasium; the core (fuzzy, sim, control) never does.
"""

try:
    import gymnasium as _gym
except ModuleNotFoundError as _exc:  # the optional extra is not installed
    if _exc.name != "gymnasium":
        raise
    raise ModuleNotFoundError(
        "floats.envs needs gymnasium, from the optional extra 'gym': "
        "pip install 'floats[gym]' (or pip install gymnasium)", name="gymnasium") from None

from ._fleet import METRIC_KEYS, OBS_NAMES
from .sailing import SailingEnv
from .vector import SailingVectorEnv

ENV_ID = "floats/Sailing-v0"

if ENV_ID not in _gym.registry:
    _gym.register(
        id=ENV_ID,
        entry_point="floats.envs.sailing:SailingEnv",
        vector_entry_point="floats.envs.vector:SailingVectorEnv",
    )

__all__ = ["ENV_ID", "METRIC_KEYS", "OBS_NAMES", "SailingEnv", "SailingVectorEnv"]

"""``SailingVectorEnv``: ``num_envs`` sailing boats as one Gymnasium vector env on ONE batch World.

Every sub-environment is a :class:`~floats.envs.SailingEnv` episode (same observation, action,
reward, termination, info and seeding rules), but all boats live in one
:class:`floats.sim.World` and are stepped by one call per control step, so the cost per step is
that of the batch simulator, not of ``num_envs`` Python envs. Per sub-env results are bit for
bit those of stepping ``num_envs`` single envs, or of ``gymnasium.vector.SyncVectorEnv`` over
them, with the same seeds and actions (tested).

Autoreset (Gymnasium 1.x, ``metadata["autoreset_mode"]``; choose with ``autoreset_mode=``):
    NEXT_STEP (default)  the step after a sub-env ends resets it: its action is ignored, it
                         returns the reset observation and info, reward 0, not done.
    SAME_STEP            a sub-env that ends is reset in the same step: the returned observation
                         is the new episode's first; ``info["final_obs"]`` / ``info["final_info"]``
                         hold the ended episode's last observation and info.
    DISABLED             ended sub-envs stay ended; reset them with
                         ``reset(options={"reset_mask": mask})`` before stepping on.
A restarted boat is restarted inside the same World (:meth:`floats.sim.World.reset_boats`: bit
for bit a fresh World's boat, its own clock from 0), so the other boats are not disturbed.

Seeding as in SyncVectorEnv: ``reset(seed=s)`` seeds sub-env i with ``s + i`` (or a list of n
seeds), and each sub-env draws its World wind seeds from its own ``np_random``; ``reset()`` with no
seed continues every sub-env's stream. Options as for SailingEnv (``course``, ``wind``,
``wind_seed``: one value for every sub-env or a list of ``num_envs``), this reset only; the boat
model and its options are fixed when the vector env is made (one World has one model).

Infos are in Gymnasium's vector form: a dict of (num_envs,) arrays, each with its ``_key`` mask.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from floats.errors import FloatsError
from floats.sim import _common

from . import _kernels
from ._fleet import Fleet, check_wind_seed, draw_wind_seed, resolve_course, resolve_wind
from .sailing import action_space_for, check_options, observation_space

VECTOR_RESET_OPTIONS = ("course", "wind", "wind_seed", "reset_mask")
#: keys of Fleet.info_arrays() whose arrays are new at every call (the others are the sensors')
_FRESH_INFO = frozenset({"e_deg", "de_deg", "true_e_deg", "desired_heading_deg",
                         "waypoint_index", "rudder_deg", "sail_deg", "wind_seed"})


def _autoreset_mode(mode) -> AutoresetMode:
    if isinstance(mode, AutoresetMode):
        return mode
    try:
        return AutoresetMode(mode)
    except ValueError:
        names = ", ".join(m.value for m in AutoresetMode)
        raise FloatsError(f"autoreset_mode: expected one of {names}, got {mode!r}") from None


class SailingVectorEnv(VectorEnv):
    """``num_envs`` SailingEnv episodes on one batch World (see the module docstring).

    Takes SailingEnv's keyword arguments plus ``num_envs`` and ``autoreset_mode``."""

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, *,
                 autoreset_mode=AutoresetMode.NEXT_STEP, course="single-25", wind="A",
                 model: str = "tracksail", rate_hz: float = 1.0, dt_s: float = 0.1,
                 time_limit_s: float = 600.0, model_options: dict | None = None,
                 sail_action: bool = False, max_rudder_change_deg: float = 90.0,
                 finish_bonus: float = 10.0, dnf_penalty: float = 10.0,
                 readings: str = "exact", no_go_deg: float | None = None):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) \
                or num_envs < 1:
            raise FloatsError(f"num_envs: expected an integer >= 1, got {num_envs!r}")
        if render_mode is not None and render_mode != "rgb_array":
            raise FloatsError(f"render_mode: the vector env renders only 'rgb_array' (one "
                              f"frame per sub-env), got {render_mode!r}")
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {"render_modes": ["rgb_array"], "render_fps": 10,
                         "autoreset_mode": self.autoreset_mode}
        self.course = resolve_course(course)
        self.wind = resolve_wind(wind)
        self.fleet = Fleet(model=model, rate_hz=rate_hz, dt_s=dt_s, time_limit_s=time_limit_s,
                           model_options=model_options, sail_action=sail_action,
                           max_rudder_change_deg=max_rudder_change_deg,
                           finish_bonus=finish_bonus, dnf_penalty=dnf_penalty,
                           readings=readings, no_go_deg=no_go_deg)
        from floats.control._firstrun import compile_first  # the boat's kernels, now, said

        kernels = ((_kernels.act, _kernels.observe, _kernels.observe_obs)  # (on the 1st step)
                   if self.fleet.readings == "exact" and self.fleet.use_kernels else ())
        kernels += (_common.set_commands,)  # (the env's commands)
        compile_first([], self.fleet.model, also=kernels,
                      say=lambda line: gym.logger.warn(f"SailingVectorEnv: {line}"))
        self.single_observation_space = observation_space()
        self.single_action_space = action_space_for(max_rudder_change_deg, sail_action)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._started = False
        self._renderers: list = []
        self._tracks: list[list] = []

    # -- helpers ------------------------------------------------------------------------------
    def _per_env(self, options, key, default, resolve):
        v = options.get(key, default)
        if isinstance(v, Sequence) and not isinstance(v, str):
            if len(v) != self.num_envs:
                raise FloatsError(f"options.{key}: got {len(v)} values for {self.num_envs} envs")
            return [resolve(x) for x in v]
        return [resolve(v)] * self.num_envs

    def _episode_setups(self, idx, options):
        """Course, wind and World seed for sub-envs ``idx``: draws each one's seed from its
        own np_random, exactly as SailingEnv.reset does."""
        courses = self._per_env(options, "course", self.course, resolve_course)
        winds = self._per_env(options, "wind", self.wind, resolve_wind)
        if "wind_seed" in options:
            ws = options["wind_seed"]
            if isinstance(ws, Sequence):
                if len(ws) != self.num_envs:
                    raise FloatsError(f"options.wind_seed: got {len(ws)} values for "
                                      f"{self.num_envs} envs")
                given = [check_wind_seed(x, "options.wind_seed") for x in ws]
            else:
                given = [check_wind_seed(ws, "options.wind_seed")] * self.num_envs
        else:
            given = None
        seeds = []
        for i in idx:
            drawn = draw_wind_seed(self._rngs[i])
            seeds.append(drawn if given is None else given[i])
        return [courses[i] for i in idx], [winds[i] for i in idx], seeds

    def _seed(self, idx, seed):
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise FloatsError(f"seed: got {len(seeds)} seeds for {self.num_envs} envs")
        for i in idx:
            if seeds[i] is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(seeds[i])

    def _infos(self, mask) -> dict:
        """Vector-form infos for the sub-envs in ``mask``, as SyncVectorEnv would build them
        from SailingEnv infos."""
        fleet = self.fleet
        infos = {}
        every = bool(mask.all())
        arrays = fleet.info_arrays()
        masks = np.repeat(mask[None, :], len(arrays), axis=0)  # a row (its own) per key
        for row, (k, v) in enumerate(arrays.items()):
            if every:  # the fleet's fresh arrays as they are, copies of its sensors' own
                arr = v if k in _FRESH_INFO else v.copy()
            else:
                arr = np.zeros_like(v) if v.dtype != object else \
                    np.full(self.num_envs, None, object)
                arr[mask] = v[mask]
            infos[k], infos[f"_{k}"] = arr, masks[row]
        ended = mask & fleet.over
        if ended.any():
            metrics = {}
            for k, v in fleet.metric_arrays().items():
                arr = np.zeros_like(v)
                arr[ended] = v[ended]
                metrics[k], metrics[f"_{k}"] = arr, ended.copy()
            infos["metrics"], infos["_metrics"] = metrics, ended.copy()
        return infos

    def _restart(self, idx, options=None) -> None:
        courses, winds, seeds = self._episode_setups(idx, options or {})
        self.fleet.restart(idx, courses, winds, seeds)
        self._autoreset[idx] = False
        if self.render_mode is not None:
            for i in idx:
                self._tracks[i] = [self._xy(i)]

    def _xy(self, i):
        s = self.fleet.s
        return float(s.x_m[i]), float(s.y_m[i])

    # -- Gymnasium vector API -------------------------------------------------------------
    def reset(self, *, seed=None, options=None):
        options = dict(check_options(options, VECTOR_RESET_OPTIONS))
        mask = options.pop("reset_mask", None)
        if mask is not None:
            if not self._started:
                raise ResetNeeded("reset: a reset_mask needs a first full reset()")
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_ or not mask.any():
                raise FloatsError(f"options.reset_mask: expected a bool array of shape "
                                  f"({self.num_envs},) with at least one True")
            idx = np.flatnonzero(mask)
            self._seed(idx, seed)
            self._restart(idx, options)
            return self.fleet.observations(), self._infos(mask)
        everyone = np.arange(self.num_envs)
        self._seed(everyone, seed)
        courses, winds, seeds = self._episode_setups(everyone, options)
        self.fleet.start(courses, winds, seeds)
        self._autoreset[:] = False
        self._started = True
        if self.render_mode is not None:
            self._tracks = [[self._xy(i)] for i in everyone]
        return self.fleet.observations(), self._infos(np.ones(self.num_envs, dtype=bool))

    def step(self, actions):
        if not self._started:
            raise ResetNeeded("step: call reset() before step()")
        fleet = self.fleet
        n = self.num_envs
        a = np.asarray(actions, dtype=np.float64)
        want = (n, 2 if fleet.sail_action else 1)
        if a.shape != want:
            if a.shape == (n,) and not fleet.sail_action:
                a = a.reshape(n, 1)
            else:
                raise FloatsError(f"actions: expected shape {want}, got {np.shape(actions)}")
        mode = self.autoreset_mode
        resetting = self._autoreset.copy() if mode == AutoresetMode.NEXT_STEP else \
            np.zeros(n, dtype=bool)
        if mode == AutoresetMode.DISABLED and fleet.over.any():
            raise ResetNeeded("step: some sub-envs have ended; reset them with "
                              "reset(options={'reset_mask': mask}) (autoreset is disabled)")
        live = ~resetting
        reward, terminated, truncated = fleet.step(
            a[:, 0], a[:, 1] if fleet.sail_action else None, live=live)
        stepped = live
        if self.render_mode is not None:
            for i in np.flatnonzero(stepped):
                self._tracks[i].append(self._xy(i))
        ended = terminated | truncated
        if mode == AutoresetMode.SAME_STEP and ended.any():
            final_obs = fleet.observations()
            final_infos = self._infos(ended)
            infos = {}
            fo = np.full(n, None, dtype=object)
            for i in np.flatnonzero(ended):
                fo[i] = final_obs[i]
            infos["final_obs"], infos["_final_obs"] = fo, ended.copy()
            infos["final_info"], infos["_final_info"] = final_infos, ended.copy()
            self._restart(np.flatnonzero(ended))
            infos.update(self._infos(np.ones(n, dtype=bool)))
        else:
            if resetting.any():
                self._restart(np.flatnonzero(resetting))
            infos = self._infos(np.ones(n, dtype=bool))
        if mode == AutoresetMode.NEXT_STEP:
            self._autoreset = ended  # (a new array, as are the step's other results)
        reward = np.where(resetting, 0.0, reward)
        return (fleet.observations(), reward.astype(np.float64, copy=False), terminated,
                truncated, infos)

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render: no render_mode was given when the env was made")
            return None
        if not self._started:
            return None
        from .render import CourseRenderer

        while len(self._renderers) < self.num_envs:
            self._renderers.append(CourseRenderer())
        return tuple(r.draw(self.fleet.courses[i], self._tracks[i], self.fleet, i)
                     for i, r in enumerate(self._renderers))

    def close_extras(self, **kwargs):
        for r in self._renderers:
            r.close()
        self._renderers = []

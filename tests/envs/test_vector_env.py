"""The batch-World vector env equals stepping single envs (and SyncVectorEnv), across autoresets."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode

import floats.envs  # noqa: F401
from floats.envs import SailingEnv, SailingVectorEnv
from floats.errors import FloatsError

KW = {"course": "single-0", "wind": "D", "time_limit_s": 60.0}


def assert_infos_equal(a, b, keys=("e_deg", "de_deg", "x_m", "y_m", "heading_deg", "time_s",
                                   "wind_seed", "rudder_deg", "sail_deg", "wind_dir_deg")):
    for k in keys:
        assert np.array_equal(a[k], b[k]), k
        assert np.array_equal(a[f"_{k}"], b[f"_{k}"]), k
    assert ("metrics" in a) == ("metrics" in b)
    if "metrics" in a:
        assert np.array_equal(a["_metrics"], b["_metrics"])
        for k in floats.envs.METRIC_KEYS:
            m = a["_metrics"]
            assert np.array_equal(a["metrics"][k][m], b["metrics"][k][m], equal_nan=True), k


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_env_equals_sync_vector_env(mode):
    n = 5
    venv = gym.make_vec("floats/Sailing-v0", num_envs=n, vectorization_mode="vector_entry_point",
                        autoreset_mode=mode, **KW)
    senv = gym.make_vec("floats/Sailing-v0", num_envs=n, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": mode}, **KW)
    assert isinstance(venv.unwrapped, SailingVectorEnv)
    assert venv.metadata["autoreset_mode"] == mode
    assert venv.single_action_space == senv.single_action_space
    assert venv.observation_space == senv.observation_space
    o1, i1 = venv.reset(seed=11)
    o2, i2 = senv.reset(seed=11)
    assert np.array_equal(o1, o2)
    assert_infos_equal(i1, i2)
    rng = np.random.default_rng(3)
    n_ends = 0
    for _ in range(150):
        a = rng.uniform(-40, 40, size=(n, 1)).astype(np.float32)
        r1, r2 = venv.step(a), senv.step(a)
        for k in range(4):
            assert np.array_equal(r1[k], r2[k]), k
        assert_infos_equal(r1[4], r2[4])
        if mode == AutoresetMode.SAME_STEP and "final_info" in r2[4]:
            assert np.array_equal(r1[4]["_final_obs"], r2[4]["_final_obs"])
            for i in np.flatnonzero(r2[4]["_final_obs"]):
                assert np.array_equal(r1[4]["final_obs"][i], r2[4]["final_obs"][i])
            assert_infos_equal(r1[4]["final_info"], r2[4]["final_info"])
        n_ends += int((r1[2] | r1[3]).sum())
    assert n_ends >= n  # every sub-env has been reset at least once
    venv.close()
    senv.close()


def test_disabled_autoreset_with_reset_mask():
    n = 3
    venv = SailingVectorEnv(n, autoreset_mode=AutoresetMode.DISABLED, **KW)
    senv = gym.vector.SyncVectorEnv([lambda: SailingEnv(**KW) for _ in range(n)],
                                    autoreset_mode=AutoresetMode.DISABLED)
    venv.reset(seed=[4, 5, 6])
    senv.reset(seed=[4, 5, 6])
    a = np.full((n, 1), 3.0, np.float32)
    while True:
        r1, r2 = venv.step(a), senv.step(a)
        for k in range(4):
            assert np.array_equal(r1[k], r2[k])
        ended = r1[2] | r1[3]
        if ended.any():
            break
    with pytest.raises(ResetNeeded):
        venv.step(a)
    o1, i1 = venv.reset(options={"reset_mask": ended})
    o2, i2 = senv.reset(options={"reset_mask": ended.copy()})
    assert np.array_equal(o1[ended], o2[ended])
    for _ in range(5):
        r1, r2 = venv.step(a), senv.step(a)
        for k in range(4):
            assert np.array_equal(r1[k], r2[k])


@pytest.mark.parametrize("courses, default, width", [
    (["single-0", "single-100", "single-50", "single-25"], "double-50", (2, 3)),  # widened
    (["single-0", "double-100", "single-50", "double-25"], "single-25", (3, 3)),  # narrower new
])
def test_per_env_courses_and_seeds_equal_single_envs_across_autoresets(courses, default, width):
    """Sub-envs on different courses (2 or 3 waypoints, so restarts widen the World's waypoint
    tables or bring narrower ones) and given wind seeds; reference: single envs stepped by hand
    with next-step autoreset."""
    n = 4
    kw = {"course": default, "wind": "H", "time_limit_s": 45.0}
    venv = SailingVectorEnv(n, **kw)
    singles = [SailingEnv(**kw) for _ in range(n)]
    obs, _ = venv.reset(seed=100, options={"course": courses, "wind_seed": [7, 8, 9, 10]})
    ref = [e.reset(seed=100 + i, options={"course": courses[i], "wind_seed": 7 + i})[0]
           for i, e in enumerate(singles)]
    assert np.array_equal(obs, np.stack(ref))
    assert venv.fleet.world._wpx.shape[1] == width[0]
    pending = np.zeros(n, bool)
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(120):
        a = rng.uniform(-30, 30, size=(n, 1)).astype(np.float32)
        obs, rew, te, tr, info = venv.step(a)
        for i, e in enumerate(singles):
            if pending[i]:
                o, _ = e.reset()
                resets += 1
                assert rew[i] == 0 and not te[i] and not tr[i]
            else:
                o, r, t1, t2, _ = e.step(a[i])
                assert (rew[i], te[i], tr[i]) == (r, t1, t2)
            assert np.array_equal(obs[i], o)
        pending = te | tr
    assert resets >= n
    assert venv.fleet.world._wpx.shape[1] == width[1]
    assert default in [c.name for c in venv.fleet.world.courses]


def test_vector_env_bad_input():
    with pytest.raises(FloatsError, match="^num_envs:"):
        SailingVectorEnv(0)
    with pytest.raises(FloatsError, match="^autoreset_mode:"):
        SailingVectorEnv(2, autoreset_mode="Sometimes")
    with pytest.raises(FloatsError, match="^render_mode:"):
        SailingVectorEnv(2, render_mode="human")
    env = SailingVectorEnv(2)
    with pytest.raises(ResetNeeded):
        env.step(np.zeros((2, 1), np.float32))
    with pytest.raises(FloatsError, match="options.course"):
        env.reset(options={"course": ["single-0"]})
    with pytest.raises(FloatsError, match="^options: unknown key 'model'"):
        env.reset(options={"model": "dynamic"})
    env.reset(seed=0)
    with pytest.raises(FloatsError, match="^actions:"):
        env.step(np.zeros((3, 1), np.float32))
    with pytest.raises(FloatsError, match="reset_mask"):
        env.reset(options={"reset_mask": np.array([1, 0])})


def test_vector_rgb_array_frames():
    env = SailingVectorEnv(2, render_mode="rgb_array", course="double-25")
    env.reset(seed=0)
    env.step(np.array([[10.0], [-10.0]], np.float32))
    frames = env.render()
    assert len(frames) == 2 and frames[0].dtype == np.uint8 and frames[0].shape[2] == 3
    assert not np.array_equal(frames[0], frames[1])
    env.close()

"""examples/fuzzy_policy.py: the fuzzy controllers as policies get simulate()'s and floats sail's
RMSE, bit for bit."""

import json

import gymnasium as gym
import pytest

import floats.envs  # noqa: F401
from floats.cli import main as floats_main
from floats.control import ControllerSpec, RunSetup, simulate

CASES = [("double-50", "G", 3), ("single-25", "I", 11)]


def floats_sail_json(capsys, course, wind, seed, spec):
    argv = ["sail", "--course", course, "--wind", wind, "--seed", str(seed), "--json",
            "--controller", spec.kind]
    if spec.kind == "it2":
        argv += ["--fou", str(spec.fou)]
    capsys.readouterr()
    assert floats_main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("course, wind, seed", CASES)
def test_t1_and_it2_fou20_match_simulate_and_floats_sail(example, capsys, course, wind, seed):
    rows = example.compare(course, wind, seed, fou=20.0)
    assert [r["controller"] for r in rows] == ["t1", "it2-fou20"]
    for r, spec in zip(rows, (ControllerSpec("t1"), ControllerSpec("it2", fou=20.0))):
        assert r["identical"], r
        assert r["env_rmse_deg"] == r["simulate_rmse_deg"]
        cli = floats_sail_json(capsys, course, wind, seed, spec)
        assert cli["rmse_deg"] == r["env_rmse_deg"]
        assert cli["n_steps"] == r["n_steps"] and cli["finished"] == r["finished"]
    assert rows[0]["env_rmse_deg"] != rows[1]["env_rmse_deg"]  # FOU 20 does sail differently


def test_every_metric_matches_simulate(example):
    env = gym.make("floats/Sailing-v0", course="double-100", wind="H")
    for spec in (ControllerSpec("t1"), ControllerSpec("it2", fou=10.0)):
        m = example.run_episode(env, example.FuzzyPolicy(spec), options={"wind_seed": 5})
        (ref,) = simulate(spec, [RunSetup("double-100", "H", 5)])
        want = ref.metrics()
        want["finish_time_s"] = float("nan") if want["finish_time_s"] is None \
            else want["finish_time_s"]
        assert m.keys() == want.keys()
        for k in m:
            assert m[k] == want[k] or (m[k] != m[k] and want[k] != want[k]), k


def test_vector_env_sails_simulates_batch(example):
    seeds = [0, 1, 2, 3, 4, 5]
    for spec in (ControllerSpec("t1"), ControllerSpec("it2", fou=20.0)):
        got = [m["rmse_deg"] for m in example.run_vector(spec, "double-25", "I", seeds)]
        ref = [r.rmse_deg for r in simulate(spec, [RunSetup("double-25", "I", s) for s in seeds])]
        assert got == ref


@pytest.mark.parametrize("kwargs", [{"model": "dynamic"}, {"rate_hz": 2.0}])
def test_file_controller_other_model_and_rate(example, test_rudder, kwargs):
    """A controller from a TOML file (the tests' own 3x3 system), on the dynamic boat (with
    tacking navigation) and at 2 Hz."""
    env = gym.make("floats/Sailing-v0", course="double-50", wind="D", **kwargs)
    for fou in (0.0, 20.0):
        spec = ControllerSpec("file", fou=fou, system_path=test_rudder)
        pol = example.FuzzyPolicy(spec, rate_hz=kwargs.get("rate_hz", 1.0))
        m = example.run_episode(env, pol, options={"wind_seed": 2})
        (ref,) = simulate(spec, [RunSetup("double-50", "D", 2)], **kwargs)
        assert m["rmse_deg"] == ref.rmse_deg and m["n_steps"] == ref.n_steps


def test_example_main_runs(example, capsys):
    assert example.main(["--course", "single-50", "--wind", "B", "--seed", "1",
                         "--vector", "3"]) == 0
    out = capsys.readouterr().out
    assert "t1" in out and "it2-fou20" in out and "False" not in out


@pytest.mark.parametrize("spec", [ControllerSpec("t1", design="weaving"),
                                  ControllerSpec("it2", fou=20.0, design="weaving")])
def test_tracksail_readings_match_simulate(example, spec):
    """readings="tracksail": the policy sees whole-degree readings (info e_deg), the boat gets an
    integer rudder, and the metrics are the true heading error's, as simulate(readings=...)."""
    # the weaving design asks for rudder changes beyond 90 degrees: let the action space hold
    # them (any |change| >= 180 reaches a rudder stop either way)
    env = gym.make("floats/Sailing-v0", course="double-50", wind="D", readings="tracksail",
                   max_rudder_change_deg=180.0)
    m = example.run_episode(env, example.FuzzyPolicy(spec), options={"wind_seed": 4})
    (ref,) = simulate(spec, [RunSetup("double-50", "D", 4)], readings="tracksail")
    (exact,) = simulate(spec, [RunSetup("double-50", "D", 4)])
    assert m["rmse_deg"] == ref.rmse_deg and m["n_steps"] == ref.n_steps
    assert ref.rmse_deg != exact.rmse_deg  # the readings do change the run

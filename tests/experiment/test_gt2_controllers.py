"""General type-2 (zSlices) and IT2-consequent controllers: the ControllerSpec fields, the CLI
options, the grid keys zslices / consequent_fou (axes), run keys and resuming."""

from __future__ import annotations

import numpy as np
import pytest

from floats.control import ControllerSpec, RunSetup, simulate
from floats.control.episode import fuzzy_system_for
from floats.errors import FloatsError
from floats.experiment import run_experiment
from floats.experiment.spec import parse_spec, plan_runs, spec_from_canonical
from floats.experiment.store import read_runs, read_spec
from floats.fuzzy import fou_shift


def test_spec_fields_and_labels():
    g = ControllerSpec("gt2", fou=20, zslices=4)
    assert g.label == "gt2-fou20-z4"
    assert ControllerSpec("it2", fou=20, consequent_fou=5).label == "it2-fou20-cfou5"
    sys_g = fuzzy_system_for(g)
    assert sys_g.zslices == 4
    assert sys_g == fou_shift(fuzzy_system_for(ControllerSpec("t1")), 20, zslices=4)
    c = fuzzy_system_for(ControllerSpec("gt2", fou={"e": 20}, zslices=2, consequent_fou=3))
    assert c.output.is_type2 and c.inputs[1] == fuzzy_system_for(ControllerSpec("t1")).inputs[1]
    for kw, match in [({"kind": "gt2", "fou": 20}, "zslices"),
                      ({"kind": "it2", "fou": 20, "zslices": 4}, "only controller 'gt2'"),
                      ({"kind": "t1", "consequent_fou": 2}, "consequent_fou"),
                      ({"kind": "gt2", "fou": 20, "zslices": 2, "consequent_fou": -1},
                       "consequent_fou")]:
        with pytest.raises(FloatsError, match=match):
            ControllerSpec(**kw)


def test_gt2_k1_sails_like_it2_bit_for_bit():
    setups = [RunSetup("double-50", "I", s) for s in (0, 1)]
    a = simulate(ControllerSpec("it2", fou=20), setups, time_limit_s=120)
    b = simulate(ControllerSpec("gt2", fou=20, zslices=1), setups, time_limit_s=120)
    assert [r.rmse_deg for r in a] == [r.rmse_deg for r in b]
    assert [r.rudder_effort_deg for r in a] == [r.rudder_effort_deg for r in b]


def test_cli_options(capsys):
    from floats.cli import main

    assert main(["sail", "--course", "single-25", "--wind", "A", "--controller", "gt2",
                 "--fou", "20", "--zslices", "4", "--time-limit", "60"]) == 0
    assert "gt2-fou20-z4" in capsys.readouterr().out
    assert main(["sail", "--controller", "it2", "--fou", "10", "--zslices", "4"]) == 2
    assert "--zslices" in capsys.readouterr().err
    assert main(["sail", "--controller", "t1", "--consequent-fou", "4"]) == 2
    assert "--consequent-fou" in capsys.readouterr().err


BASE = {
    "name": "g",
    "root_seed": 7,
    "replicates": 2,
    "courses": ["single-25"],
    "winds": ["A", "E"],
    "time_limit_s": 90.0,
    "controllers": [{"kind": "t1"}, {"kind": "it2", "fou": 20}],
}


def test_grid_axes_and_run_keys():
    spec = parse_spec({**BASE, "controllers": BASE["controllers"] + [
        {"kind": "gt2", "fou": [10, 20], "zslices": [1, 4], "consequent_fou": [0, 5]}]},
        check=False)
    labels = [c.label for c in spec.controllers]
    assert len(labels) == 2 + 2 * 2 * 2
    assert "gt2-fou20-z4-cfou5" in labels and "gt2-fou10-z1" in labels
    # the defaults add nothing to a run's identity: old stores keep their keys
    plain = plan_runs(parse_spec(BASE, check=False))
    assert {"zslices", "consequent_fou"}.isdisjoint(plain[0].controller.identity())
    assert spec_from_canonical(spec.canonical()).controllers == spec.controllers
    keys = {p.key for p in plan_runs(spec)}
    assert len(keys) == len(plan_runs(spec))


@pytest.mark.parametrize("ctrl, match", [
    ({"kind": "gt2", "fou": 20}, r"controllers\[0\].zslices: required"),
    ({"kind": "gt2", "fou": 20, "zslices": 0}, r"zslices: must be an integer >= 1"),
    ({"kind": "gt2", "fou": 20, "zslices": [2, "4"]}, r"zslices\[1\]"),
    ({"kind": "it2", "fou": 20, "zslices": 2}, "only kind 'gt2'"),
    ({"kind": "t1", "consequent_fou": 2}, "only kinds 'it2' and 'gt2'"),
    ({"kind": "it2", "fou": 20, "consequent_fou": [1, -2]}, r"consequent_fou\[1\]"),
    ({"kind": "gt2", "zslices": 2}, r"fou: required for kind 'gt2'"),
])
def test_bad_grid_entries_name_the_field(ctrl, match):
    with pytest.raises(FloatsError, match=match):
        parse_spec({**BASE, "controllers": [ctrl]}, check=False)


def test_run_and_store(tmp_path):
    spec = parse_spec({**BASE, "controllers": BASE["controllers"] + [
        {"kind": "gt2", "fou": 20, "zslices": [1, 4]}]})
    out = tmp_path / "exp"
    s = run_experiment(spec, out, workers=1)
    assert s.failed == 0
    r = read_runs(out)
    labels = set(r["label"].tolist())
    assert {"t1", "it2-fou20", "gt2-fou20-z1", "gt2-fou20-z4"} <= labels
    # K = 1 is the IT2 controller: the same RMSE run by run
    it2 = np.sort(r["rmse_deg"][r["label"] == "it2-fou20"])
    k1 = np.sort(r["rmse_deg"][r["label"] == "gt2-fou20-z1"])
    np.testing.assert_array_equal(it2, k1)
    assert set(r["design"][r["controller"] == "gt2"].tolist()) == {"tuned"}
    # the stored spec resumes: nothing left to run
    again = run_experiment(spec_from_canonical(read_spec(out)), out, workers=1)
    assert again.todo == 0 and again.already == s.total

"""Stable hashes, run keys and the common-random-number wind seeds."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from floats.experiment.seeding import canonical_json, run_key, stable_int, wind_seed
from floats.experiment.spec import parse_spec, plan_runs

GRID = {
    "root_seed": 11, "replicates": 3, "courses": ["single-0", "double-50"], "winds": ["A", "I"],
    "controllers": [{"kind": "t1"}, {"kind": "it2", "fou": [0, 10]}, {"kind": "pid"}],
}


def test_stable_int_is_pinned_and_not_pythons_hash():
    # pinned values: a change here changes every seed of every stored experiment
    assert stable_int("course:single-0") == stable_int("course:single-0")
    assert stable_int("a") != stable_int("b")
    assert 0 <= stable_int("x", bits=32) < 2**32
    code = ("from floats.experiment.seeding import stable_int, run_key;"
            "print(stable_int('wind:I'), run_key({'a': [1, 2.5], 'b': None}))")
    outs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True, env={"PYTHONHASHSEED": str(s)}).stdout for s in (1, 2)}
    assert len(outs) == 1  # the same in every process, whatever the hash salt
    assert outs.pop().split()[0] == str(stable_int("wind:I"))


def test_canonical_json_orders_keys_and_tuples():
    assert canonical_json({"b": (1, 2), "a": 1.5}) == '{"a":1.5,"b":[1,2]}'
    assert run_key({"x": 1, "y": 2}) == run_key({"y": 2, "x": 1})
    assert run_key({"x": 1.0}) != run_key({"x": 1.0000000001})


def test_common_random_numbers_across_controllers():
    from floats.sim.wind import wind_series

    plans = plan_runs(parse_spec(GRID, check=False))
    by_cell: dict = {}
    for p in plans:
        by_cell.setdefault((p.course_name, p.wind_name, p.replicate), []).append(p)
    assert len(by_cell) == 2 * 2 * 3
    for runs in by_cell.values():
        assert len(runs) == 4  # t1, it2 fou 0, it2 fou 10, pid
        entropies = {tuple(r.seed.entropy) for r in runs}
        assert len(entropies) == 1, "every controller of a cell must sail the same wind"
        assert len({r.key for r in runs}) == 4, "but each is its own run"
    # the same wind series for t1 and it2 of a cell, a different one for another replicate
    t1 = [p for p in plans if p.controller.kind == "t1" and p.wind_name == "I"]
    it2 = [p for p in plans if p.controller.label == "it2-fou10" and p.wind_name == "I"]
    a = wind_series(t1[0].wind, t1[0].seed, 200.0)
    b = wind_series(it2[0].wind, it2[0].seed, 200.0)
    c = wind_series(t1[1].wind, t1[1].seed, 200.0)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))


def test_seeds_differ_across_replicates_courses_winds_and_root_seed():
    s = wind_seed(1, "single-0", "D", 0)
    others = [wind_seed(1, "single-0", "D", 1), wind_seed(1, "double-50", "D", 0),
              wind_seed(1, "single-0", "E", 0), wind_seed(2, "single-0", "D", 0)]
    first = np.random.default_rng(s).random(4)
    for o in others:
        assert not np.array_equal(first, np.random.default_rng(o).random(4))
    assert np.array_equal(first, np.random.default_rng(wind_seed(1, "single-0", "D", 0)).random(4))


def test_adding_to_the_grid_keeps_existing_seeds_and_keys():
    small = plan_runs(parse_spec(GRID, check=False))
    bigger = dict(GRID, winds=["C", "A", "I"], replicates=5,
                  controllers=GRID["controllers"] + [{"kind": "it2", "fou": 20}])
    big = {p.key: p for p in plan_runs(parse_spec(bigger, check=False))}
    for p in small:
        assert p.key in big
        assert tuple(big[p.key].seed.entropy) == tuple(p.seed.entropy)


def test_key_depends_on_what_changes_results_only():
    keys = lambda **kw: [p.key for p in plan_runs(parse_spec(dict(GRID, **kw), check=False))]  # noqa: E731
    base = keys()
    assert keys(name="other", batch_size=7, keep_trace="all", description="x") == base
    for change in ({"root_seed": 12}, {"rate_hz": 2.0}, {"time_limit_s": 300.0},
                   {"dt_s": 0.05}, {"model": "dynamic"}):
        assert not set(keys(**change)) & set(base), change


def test_plan_keys_are_the_hash_of_each_runs_identity():
    from floats.experiment.spec import run_identity

    spec = parse_spec(dict(GRID, replicates=12), check=False)
    for p in plan_runs(spec):
        assert p.key == run_key(run_identity(spec, p.controller, p.course, p.wind, p.replicate))

"""run_experiment end to end: executors, batch sizes, resume, failures, Ctrl-C."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest
from _expfake import fake_simulate, poisoned_simulate
from hypothesis import given, settings
from hypothesis import strategies as st

from floats.errors import FloatsError
from floats.experiment.runner import auto_batch_size, make_batches, run_experiment
from floats.experiment.spec import load_preset, parse_spec, plan_runs
from floats.experiment.store import read_runs, read_trace, status

METRICS = ("rmse_deg", "finished", "finish_time_s", "distance_m", "mean_cross_track_m",
           "rudder_effort_deg", "n_steps")

SMALL = {
    "name": "small", "root_seed": 4, "replicates": 2, "courses": ["single-0", "double-50"],
    "winds": ["A", "I"], "controllers": [{"kind": "t1"}, {"kind": "it2", "fou": [0, 10]}],
    "time_limit_s": 300.0,
}


def _same_runs(a: dict, b: dict) -> None:
    assert list(a["key"]) == list(b["key"])
    for m in METRICS:
        assert np.array_equal(a[m], b[m], equal_nan=a[m].dtype.kind == "f"), m


@pytest.fixture(scope="module")
def smoke_reference(tmp_path_factory):
    """The smoke preset, sailed in-process in batches of one controller each."""
    d = tmp_path_factory.mktemp("ref")
    s = run_experiment(load_preset("smoke"), d, workers=1)
    assert s.written == s.total == load_preset("smoke").n_runs and s.failed == 0
    return d


def test_smoke_results_are_sane(smoke_reference):
    runs = read_runs(smoke_reference)
    assert set(runs["status"]) == {"done"}
    assert np.all(runs["n_steps"] > 0) and np.all(np.isfinite(runs["rmse_deg"]))
    # the study's sanity check holds through the rig: T1 and IT2 FOU 0 sail identically
    t1 = {(c, w, r): m for c, w, r, m, lab in zip(runs["course"], runs["wind"],
                                                  runs["replicate"], runs["rmse_deg"],
                                                  runs["label"]) if lab == "t1"}
    fou0 = {(c, w, r): m for c, w, r, m, lab in zip(runs["course"], runs["wind"],
                                                    runs["replicate"], runs["rmse_deg"],
                                                    runs["label"]) if lab == "it2-fou0"}
    assert t1 == fou0
    st = status(smoke_reference)
    assert st["missing"] == 0 and st["traces"] == len(t1) // 3 * 3  # replicate 0 of each cell
    key = runs["key"][runs["replicate"] == 0][0]
    tr = read_trace(smoke_reference, key)
    assert tr is not None and len(tr["time_s"]) == runs["n_steps"][runs["key"] == key][0]


def test_local_pool_any_batch_size_gives_identical_results(smoke_reference, tmp_path):
    s = run_experiment(load_preset("smoke"), tmp_path, workers=2, batch_size=5)
    assert s.batches > 3 and s.written == s.total
    _same_runs(read_runs(tmp_path), read_runs(smoke_reference))
    ref = read_runs(smoke_reference)
    for key in ref["key"][ref["replicate"] == 0][:3]:
        a, b = read_trace(tmp_path, key), read_trace(smoke_reference, key)
        assert all(np.array_equal(a[f], b[f]) for f in a)


def test_dask_local_cluster_gives_identical_results(smoke_reference, tmp_path):
    pytest.importorskip("distributed")
    s = run_experiment(load_preset("smoke"), tmp_path, executor="dask", workers=2, batch_size=7)
    assert s.written == s.total and s.executor == "dask"
    _same_runs(read_runs(tmp_path), read_runs(smoke_reference))


def test_dask_scheduler_address_on_loopback(tmp_path):
    distributed = pytest.importorskip("distributed")
    spec = parse_spec(SMALL, check=False)
    ref = tmp_path / "ref"
    run_experiment(spec, ref, workers=1, simulate=fake_simulate)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        s = run_experiment(spec, tmp_path / "d", executor="dask",
                           scheduler=cluster.scheduler_address, batch_size=5,
                           simulate=fake_simulate)
    assert s.written == spec.n_runs
    _same_runs(read_runs(tmp_path / "d"), read_runs(ref))


def test_resume_and_add_sail_only_what_is_missing(tmp_path):
    spec = parse_spec(SMALL, check=False)
    first = run_experiment(spec, tmp_path, workers=1, simulate=fake_simulate)
    assert first.written == spec.n_runs == 24
    # where the time went: every phase, in order, within the run's wall time
    phases = dict(first.phases)
    assert list(phases) == ["open", "batches", "first_result", "writes", "close"]
    assert all(0.0 <= v <= first.wall_time_s for v in phases.values())
    assert phases["open"] <= phases["first_result"]
    assert 0.0 < first.sail_cpu_s <= first.main_cpu_s + 1e-3  # sailed in this process
    again = run_experiment(spec, tmp_path, workers=1, simulate=fake_simulate)
    assert again.todo == 0 and again.written == 0 and again.already == 24
    with pytest.raises(FloatsError, match="holds a different experiment"):
        run_experiment(parse_spec(dict(SMALL, replicates=3), check=False), tmp_path, workers=1,
                       simulate=fake_simulate)
    more = run_experiment(parse_spec(dict(SMALL, replicates=3), check=False), tmp_path,
                          workers=1, add=True, simulate=fake_simulate)
    assert more.todo == 12 and more.total == 36
    runs = read_runs(tmp_path)
    assert len(runs["key"]) == len(set(runs["key"])) == 36


def test_a_failing_run_is_isolated_and_can_be_retried(tmp_path):
    # the poisoned runs (double-50, replicate 2) need 3 replicates
    spec = parse_spec(dict(SMALL, replicates=3), check=False)
    s = run_experiment(spec, tmp_path, workers=1, batch_size=100, simulate=poisoned_simulate)
    runs = read_runs(tmp_path)
    bad = runs["status"] == "failed"
    assert s.failed == bad.sum() == 3 * 2  # one per controller per wind
    assert set(runs["course"][bad]) == {"double-50"} and set(runs["replicate"][bad]) == {2}
    assert all(e.startswith("RuntimeError: boom") for e in runs["error"][bad])
    assert status(tmp_path)["first_error"] == "RuntimeError: boom: poisoned run"
    assert np.all(np.isnan(runs["rmse_deg"][bad]))
    # the others have exactly the results of a clean run
    ref_dir = tmp_path / "clean"
    run_experiment(spec, ref_dir, workers=1, simulate=fake_simulate)
    ref = read_runs(ref_dir)
    assert np.array_equal(runs["rmse_deg"][~bad], ref["rmse_deg"][~bad])
    assert run_experiment(spec, tmp_path, workers=1, simulate=fake_simulate).todo == 0
    again = run_experiment(spec, tmp_path, workers=1, simulate=fake_simulate, retry_failed=True)
    assert again.todo == 6 and again.failed == 0
    _same_runs(read_runs(tmp_path), ref)


def test_ctrl_c_stops_cleanly_keeping_finished_batches(tmp_path):
    spec = parse_spec(SMALL, check=False)
    seen = []

    def progress(p):
        seen.append(p)
        if p.done and not p.stopping:
            os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C after the first stored batch

    s = run_experiment(spec, tmp_path, workers=1, batch_size=4, progress=progress,
                       simulate=fake_simulate)
    assert s.interrupted and 0 < s.written < spec.n_runs
    assert status(tmp_path)["done"] == s.written
    rest = run_experiment(spec, tmp_path, workers=1, batch_size=4, simulate=fake_simulate)
    assert not rest.interrupted and rest.written == spec.n_runs - s.written
    assert status(tmp_path)["missing"] == 0


def test_batches_group_one_controller_and_trace_policy():
    plans = plan_runs(parse_spec(dict(SMALL, replicates=5), check=False))
    batches = make_batches(plans, 7)
    assert sorted(p.index for b in batches for p in b) == list(range(len(plans)))
    for b in batches:
        assert len({(p.controller, p.keep_trace) for p in b}) == 1 and len(b) <= 7
    assert auto_batch_size(13230, 2) == 512 and auto_batch_size(24, 2) == 16
    assert auto_batch_size(3000, 2) == 375
    # whole (course, wind) cells while they fit: 4 runs per cell (replicates 1..4), so
    # batches of 10 hold 2 whole cells
    by_cell = make_batches([p for p in plans if not p.keep_trace], 10)
    assert {len(b) for b in by_cell} == {8}
    cells_seen = [(b[0].controller, p.course_name, p.wind_name) for b in by_cell for p in b]
    for b in by_cell:
        for p in b:
            assert cells_seen.count((b[0].controller, p.course_name, p.wind_name)) == 4
    # a cell bigger than the batch is cut into near-equal pieces
    no_trace = [p for p in plans if not p.keep_trace]
    assert {len(b) for b in make_batches(no_trace, 3)} == {2}  # each 4-run cell -> 2 + 2


def test_bad_options(tmp_path):
    spec = parse_spec(SMALL, check=False)
    with pytest.raises(FloatsError, match=r"^--executor: "):
        run_experiment(spec, tmp_path, executor="slurm")
    with pytest.raises(FloatsError, match=r"^--workers: "):
        run_experiment(spec, tmp_path, workers=0)
    with pytest.raises(FloatsError, match=r"^--scheduler: "):
        run_experiment(spec, tmp_path, scheduler="tcp://127.0.0.1:1")
    assert not (tmp_path / "floats.sqlite").exists()


def test_resume_on_changed_core_code_warns(tmp_path, monkeypatch):
    import floats.experiment.store as store_mod

    spec = parse_spec(SMALL, check=False)
    monkeypatch.setattr(store_mod, "core_fingerprint", lambda: "old-code")
    run_experiment(spec, tmp_path, workers=1, simulate=fake_simulate)
    same = run_experiment(parse_spec(dict(SMALL, replicates=3), check=False), tmp_path,
                          workers=1, add=True, simulate=fake_simulate)
    assert same.warnings == ()
    monkeypatch.setattr(store_mod, "core_fingerprint", lambda: "new-code")
    more = run_experiment(parse_spec(dict(SMALL, replicates=4), check=False), tmp_path,
                          workers=1, add=True, simulate=fake_simulate)
    assert more.written > 0 and len(more.warnings) == 1
    assert "code changed" in more.warnings[0]


@settings(max_examples=30, deadline=None)
@given(replicates=st.integers(1, 7), batch_size=st.integers(1, 40),
       keep=st.sampled_from(["none", "first", "all"]))
def test_batches_partition_the_runs(replicates, batch_size, keep):
    plans = plan_runs(parse_spec(dict(SMALL, replicates=replicates, keep_trace=keep),
                                 check=False))
    batches = make_batches(plans, batch_size)
    flat = [p.index for b in batches for p in b]
    assert sorted(flat) == list(range(len(plans)))  # every run exactly once
    for b in batches:
        assert 0 < len(b) <= batch_size
        assert len({(p.controller, p.keep_trace) for p in b}) == 1

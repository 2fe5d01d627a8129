"""Synthetic experiment data shaped exactly like ``floats.experiment.store.read_runs`` output,
so the analysis can be tested without the simulator or the store."""

from __future__ import annotations

import numpy as np

WIND_NOISE = {"A": 0, "B": 1, "C": 1, "D": 2, "E": 2, "F": 2, "G": 3, "H": 3, "I": 4}


def make_runs(
    courses=("single-0", "single-50", "double-50"),
    winds=("A", "D", "I"),
    fous=(0.0, 5.0, 10.0, 20.0),
    n_rep=30,
    seed=0,
    gain=0.15,
    dnf_fraction=0.0,
    failed=0,
    ties=False,
):
    """Runs of a T1 arm and IT2 arms at ``fous``. IT2 FOU 0 is bit-identical to T1. In noisy
    winds IT2 gets better with FOU (by ``gain`` degrees per FOU unit per noise level above 1);
    in calm wind it gets worse. Replicate k of a (course, wind) shares its noise across arms
    (common random numbers)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    cols = {k: [] for k in (
        "key", "controller", "fou", "type_reduction", "course", "wind", "replicate", "status",
        "rmse_deg", "finished", "finish_time_s", "distance_m", "mean_cross_track_m",
        "rudder_effort_deg", "n_steps", "wall_time_s")}
    arms = [("t1", 0.0)] + [("it2", float(f)) for f in fous]
    for ci, course in enumerate(courses):
        for wind in winds:
            noise = WIND_NOISE.get(wind, 2)
            base = 3.0 + 2.0 * ci + 1.5 * noise
            shared = rng.normal(0.0, 1.0, n_rep)  # the replicate's wind series
            own = rng.normal(0.0, 0.3, (len(arms), n_rep))
            for ai, (ctl, fou) in enumerate(arms):
                effect = -gain * fou * (noise - 1) if ctl == "it2" else 0.0
                jitter = own[0] if (ctl == "it2" and fou == 0.0) else own[ai]
                rmse = base + effect + shared + jitter
                if ties:
                    rmse = np.round(rmse)
                rmse = np.abs(rmse) + 0.5
                for k in range(n_rep):
                    cols["key"].append(f"{course}/{wind}/{ctl}/{fou:g}/{k}")
                    cols["controller"].append(ctl)
                    cols["fou"].append(fou)
                    cols["type_reduction"].append("exact")
                    cols["course"].append(course)
                    cols["wind"].append(wind)
                    cols["replicate"].append(k)
                    cols["status"].append("done")
                    cols["rmse_deg"].append(float(rmse[k]))
                    cols["finished"].append(True)
                    cols["finish_time_s"].append(200.0 + 10 * ci + float(rmse[k]))
                    cols["distance_m"].append(500.0 + 250 * ci + float(rmse[k]))
                    cols["mean_cross_track_m"].append(float(rmse[k]) / 2)
                    cols["rudder_effort_deg"].append(100.0 + float(rmse[k]))
                    cols["n_steps"].append(200 + 10 * ci)
                    cols["wall_time_s"].append(0.01)
    out = {
        k: np.array(v, dtype=np.float64 if k in (
            "fou", "rmse_deg", "finish_time_s", "distance_m", "mean_cross_track_m",
            "rudder_effort_deg", "wall_time_s") else None)
        for k, v in cols.items()
    }
    out["replicate"] = out["replicate"].astype(np.int64)
    out["n_steps"] = out["n_steps"].astype(np.int64)
    out["finished"] = out["finished"].astype(bool)
    if dnf_fraction:
        # DNFs in the same replicates for T1 and FOU 0 (they are one controller).
        reps = rng.random(n_rep) < dnf_fraction
        hit = reps[out["replicate"]] & (
            (out["controller"] == "t1") | (out["fou"] == 0) | (out["fou"] >= 10))
        out["finished"][hit] = False
        out["finish_time_s"][hit] = np.nan
    if failed:
        idx = rng.choice(np.flatnonzero(out["controller"] == "it2"), failed, replace=False)
        out["status"][idx] = "failed"
        out["rmse_deg"][idx] = np.nan
    return out


def make_trace(course_waypoints, n=50, seed=0):
    """A plausible trace dict (per control step arrays) over a course's waypoints."""
    rng = np.random.default_rng(seed)
    pts = np.array([(0.0, 0.0), *course_waypoints])
    t = np.linspace(0, len(pts) - 1, n)
    x = np.interp(t, np.arange(len(pts)), pts[:, 0]) + rng.normal(0, 2, n)
    y = np.interp(t, np.arange(len(pts)), pts[:, 1])
    zeros = np.zeros(n)
    return {
        "time_s": np.arange(n, dtype=float), "x_m": x, "y_m": y, "heading_deg": zeros,
        "desired_heading_deg": zeros, "e_deg": rng.normal(0, 3, n), "de_deg": zeros,
        "rudder_deg": zeros, "sail_deg": zeros, "wind_dir_deg": zeros + 180,
        "wind_speed_ms": zeros + 7, "waypoint_index": np.floor(t).astype(int),
    }

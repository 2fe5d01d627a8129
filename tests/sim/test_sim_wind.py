"""Wind: limits, mean and spread, changes every 4 s, same seed same series, errors."""

import numpy as np
import pytest
from scipy import stats

from floats.errors import FloatsError
from floats.sim import (
    WIND_CONFIGS,
    WindConfig,
    World,
    constant_wind,
    get_wind,
    uniform_wind,
    wind_series,
)

LIMITS = {
    "A": ((180, 180), (7, 7)),
    "B": ((180, 180), (4, 10)),
    "C": ((160, 200), (7, 7)),
    "D": ((160, 200), (4, 10)),
    "E": ((180, 180), (1, 13)),
    "F": ((140, 220), (7, 7)),
    "G": ((160, 200), (1, 13)),
    "H": ((140, 220), (4, 10)),
    "I": ((140, 220), (1, 13)),
}


def test_study_table():
    assert WIND_CONFIGS == tuple("ABCDEFGHI")
    for name, (d, s) in LIMITS.items():
        w = get_wind(name)
        assert w.dir_limits_deg == d and w.speed_limits_ms == s
        assert w.period_s == 4.0 and w.sd_fraction == 0.25 and w.kind == "gaussian"
    assert get_wind("d") == get_wind("D")


def pooled(name, seeds=range(40), duration=600.0):
    d, s = [], []
    for k in seeds:
        _, dd, ss = wind_series(name, k, duration)
        d.append(dd)
        s.append(ss)
    return np.concatenate(d), np.concatenate(s)


@pytest.mark.parametrize("name", WIND_CONFIGS)
def test_values_within_limits(name):
    d, s = pooled(name, seeds=range(20))
    (dlo, dhi), (slo, shi) = LIMITS[name]
    assert d.min() >= dlo and d.max() <= dhi
    assert s.min() >= slo and s.max() <= shi
    if dlo == dhi:
        assert np.all(d == dlo)
    if slo == shi:
        assert np.all(s == slo)


@pytest.mark.parametrize("name", ["D", "I"])
def test_mean_and_spread_match_truncated_gaussian(name):
    """Redraw => Gaussian truncated at +-2 sd: mean at the middle, sd = 0.8796 * sd."""
    d, s = pooled(name)
    trunc_sd = stats.truncnorm(-2, 2).std()
    for values, (lo, hi) in zip((d, s), LIMITS[name]):
        sd = 0.25 * (hi - lo)
        assert abs(values.mean() - (lo + hi) / 2) < 0.05 * sd
        assert values.std() == pytest.approx(trunc_sd * sd, rel=0.04)
        # no pile-up at the limits (clipping would put ~2.3 % of draws exactly on each)
        assert np.mean(values == lo) < 0.002 and np.mean(values == hi) < 0.002
    # and the shape is Gaussian, not uniform: a KS test against the truncated normal
    lo, hi = LIMITS[name][1]
    z = (s - (lo + hi) / 2) / (0.25 * (hi - lo))
    assert stats.kstest(z, stats.truncnorm(-2, 2).cdf).pvalue > 1e-3


def test_sd_fraction_is_configurable():
    w = WindConfig("wide", (100, 260), (2, 12), sd_fraction=0.1)
    _, d, _ = wind_series(w, 3, 4000)
    assert d.std() == pytest.approx(0.1 * 160 * stats.truncnorm(-5, 5).std(), rel=0.1)


def test_changes_every_4_s_in_the_world():
    world = World("single-0", "I", [11], time_limit_s=120)
    dirs, speeds = [], []
    for _ in range(1000):  # 100 s
        s = world.sensors()
        dirs.append(s.wind_dir_deg[0])
        speeds.append(s.wind_speed_ms[0])
        world.step(0.0, 0.0)
    dirs, speeds = np.array(dirs), np.array(speeds)
    changed = np.flatnonzero((np.diff(dirs) != 0) | (np.diff(speeds) != 0)) + 1
    assert np.array_equal(changed, np.arange(40, 1000, 40))  # ticks 40, 80, ...: t = 4 s, 8 s, ...
    _, d, sp = wind_series("I", 11, 120)
    assert np.array_equal(dirs[::40], d[:25]) and np.array_equal(speeds[::40], sp[:25])


def test_same_seed_same_series_and_seedsequence():
    a = wind_series("I", 5, 600)
    b = wind_series("I", 5, 600)
    c = wind_series("I", np.random.SeedSequence(5), 600)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert all(np.array_equal(x, y) for x, y in zip(a, c))
    other = wind_series("I", 6, 600)
    assert not np.array_equal(a[1], other[1])
    ss = np.random.SeedSequence(1234, spawn_key=(3,))
    e = wind_series("G", ss, 100)
    ss.spawn(2)  # spawning elsewhere does not change the stream
    assert np.array_equal(e[1], wind_series("G", ss, 100)[1])


def test_prefix_stable_and_common_shape():
    short = wind_series("I", 9, 100)
    long = wind_series("I", 9, 2000)
    n = short[1].size
    assert np.array_equal(short[1], long[1][:n]) and np.array_equal(short[2], long[2][:n])
    # seed k gives the same standard draws in every config: D and I share their shape
    _, d_d, s_d = wind_series("D", 9, 600)
    _, d_i, s_i = wind_series("I", 9, 600)
    assert np.allclose((d_d - 180) / 10, (d_i - 180) / 20)
    assert np.allclose((s_d - 7) / 1.5, (s_i - 7) / 3)
    _, _, s_b = wind_series("B", 9, 600)
    assert np.array_equal(s_b, s_d)


def test_uniform_tracksail_model():
    w = get_wind("tracksail")
    assert w.kind == "uniform" and w.period_s == 10.0
    d, s = pooled("tracksail", seeds=range(30), duration=1000)
    assert d.min() >= 140 and d.max() <= 220 and s.min() >= 1 and s.max() <= 13
    assert abs(d.mean() - 180) < 2.0 and abs(s.mean() - 7) < 0.3
    assert d.std() == pytest.approx(80 / np.sqrt(12), rel=0.05)
    assert uniform_wind(changewind_s=4).period_s == 5.0


def test_constant_wind():
    w = constant_wind(90, 3)
    _, d, s = wind_series(w, 0, 50)
    assert np.all(d == 90) and np.all(s == 3)
    assert not w.is_random


def test_direction_limits_across_north():
    w = WindConfig("north", (340, 380), (5, 5))
    _, d, _ = wind_series(w, 1, 4000)
    assert np.all((d >= 340) | (d <= 20)) and np.all((d >= 0) & (d < 360))


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: get_wind("Z"), "wind"),
        (lambda: get_wind(3), "wind"),
        (lambda: WindConfig("x", (200, 100), (1, 2)), "dir_limits_deg"),
        (lambda: WindConfig("x", (100, 200), (-1, 2)), "speed_limits_ms"),
        (lambda: WindConfig("x", (100, 200), (1, 2), sd_fraction=float("nan")), "sd_fraction"),
        (lambda: WindConfig("x", (100, 200), (1, 2), period_s=0), "period_s"),
        (lambda: WindConfig("x", (100, 200), (1, 2), kind="weibull"), "kind"),
        (lambda: WindConfig("x", (100, 200), (1, 2), kind="constant"), "kind"),
        (lambda: uniform_wind(changewind_s=-1), "changewind_s"),
        (lambda: wind_series("A", -3, 10), "seeds"),
        (lambda: wind_series("A", "seven", 10), "seeds"),
        (lambda: wind_series("A", 1, float("nan")), "duration_s"),
    ],
)
def test_bad_wind_input(make, field):
    with pytest.raises(FloatsError, match=field):
        make()


def test_directions_wrap_into_0_360():
    w = WindConfig("n", (-1e-17, -1e-17), (5, 5))
    _, d, _ = wind_series(w, 0, 10)
    assert np.all((d >= 0) & (d < 360))
    w = WindConfig("n2", (-30, 30), (5, 5))
    _, d, _ = wind_series(w, 0, 4000)
    assert np.all((d >= 0) & (d < 360)) and np.any(d > 300) and np.any(d < 30)


def test_unit_stream_cache_gives_the_values_drawn_afresh(monkeypatch):
    """World() reuses a seed's unit stream across batches (per process): cold, warm, a longer
    series than cached, and a cache too small to hold anything all give the same wind."""
    from floats.sim import wind as wind_mod

    seeds = [np.random.SeedSequence([3, 1, k]) for k in range(5)] + [7, 8]
    winds = [wind_mod.get_wind(w) for w in "ABCDEFI"]

    def table(n):
        return wind_mod.wind_table(winds, seeds, n)

    monkeypatch.setattr(wind_mod, "_UNIT_CACHE", {})
    monkeypatch.setattr(wind_mod, "_unit_cache_bytes", 0)
    cold = table(300)
    assert wind_mod._UNIT_CACHE  # filled
    warm = table(300)
    short = table(40)     # a prefix of the cached streams
    longer = table(700)   # longer than cached: drawn again, replaces the entry
    monkeypatch.setattr(wind_mod, "_UNIT_CACHE_LIMIT", 1)  # nothing fits: no caching at all
    wind_mod._UNIT_CACHE.clear()
    monkeypatch.setattr(wind_mod, "_unit_cache_bytes", 0)
    uncached = table(700)
    assert not wind_mod._UNIT_CACHE
    for i, (w, s) in enumerate(zip(winds, seeds)):
        _, d, v = wind_mod.wind_series(w, s, 699 * w.period_s)
        for tab, n in ((cold, 300), (warm, 300), (short, 40), (longer, 700), (uncached, 700)):
            assert tab[0][i].tobytes() == d[:n].tobytes()
            assert tab[1][i].tobytes() == v[:n].tobytes()

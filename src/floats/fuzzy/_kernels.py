"""Numba kernels of the fuzzy engine (compiled on first use, cached on disk).

Everything per row lives here: membership evaluation, firing, aggregation and every
type-reduction. One function computes each quantity (a T1 centroid, a firing strength, an
aggregated set) and every path calls that same function, which is what makes an IT2 system
whose lower MFs equal its upper MFs give bit for bit the T1 answer.

Encodings (built by :mod:`floats.fuzzy._compiled`):

* a membership function is ``code`` (0 trapezoid, 1 Gaussian, 2 piecewise linear), ``mod``
  (0 plain, 1 union of horizontal moves in [-s, s], 2 intersection of those moves, 3 lower MF
  made by scale/lag from the plain MF) and ``par`` (10 floats):

  - trapezoid: a, b, c, d, height (a triangle has b == c; shoulders use a = b = -inf or
    c = d = inf);
  - Gaussian: mean, sigma, -, -, height;
  - piecewise linear: offset, count into the flat point arrays ``plx``/``ply``, -, -, height;
  - par[5] = s for mods 1 and 2; par[5..7] = scale, lag_left, lag_right and par[8..9] = the
    core [lo, hi] of the plain MF (where it reaches its height) for mod 3.
* consequents: ``cgrid[0]`` holds each output set's (upper) MF on the output grid; with IT2
  consequents (``cons_t2``) ``cgrid[1]`` holds the lower MFs, the upper aggregated set is made
  from (upper firing, upper MF) and the lower one from (lower firing, lower MF); for centre of
  sets ``ccent[0]`` / ``ccent[1]`` are the ends of each consequent's centroid interval (equal
  for type-1 consequents); :func:`infer` documents how the arrays are packed. The exact
  centroid of an IT2 system with type-1 consequents does not walk the grid: the aggregated sets
  are a few pieces (a consequent's MF, a constant, a gap) and their sums at any switch point come
  from prefix sums over the grid precomputed per consequent (:func:`_pieces`, :func:`_seg_end`);
  every other path adds up the grid points. Codes 3
  (two-sided Gaussian: s1, c1, s2, c2, height) and 4 (generalised bell: a, b, c, -, height)
  are the MATLAB gauss2mf / gbellmf shapes.
* type-reduction algorithm codes: 0 exact, 1 KM, 2 EKM, 3 EIASC, 4 Nie-Tan, 5 Wu-Mendel,
  6 Begian-Melek-Mendel; form codes: 0 centroid, 1 centre of sets.
"""

from __future__ import annotations

import numpy as np
from numba import njit

ALG_EXACT, ALG_KM, ALG_EKM, ALG_EIASC, ALG_NT, ALG_WM, ALG_BMM = range(7)
FORM_CENTROID, FORM_COS = 0, 1
# the ``general`` argument of :func:`infer` and :func:`reduce_interval`: GENERAL compiles every
# form and type-reduction; None compiles only the centroid form's exact type-reduction (numba
# drops the branches under ``general is not None`` before typing them), which is all the study
# and every type-1 system need, so that a first run compiles about half of the engine
GENERAL = np.int64(1)
TINY = 2.2250738585072014e-308  # smallest normal float64


# ---------------------------------------------------------------------------------------------
# membership functions
@njit(cache=True, error_model="numpy")
def _trap(a, b, c, d, h, x):
    """The trapezoid (a, b, c, d) of height h at x."""
    if x < a or x > d:
        return 0.0
    if x < b:
        return h * (x - a) / (b - a)
    if x <= c:
        return h
    return h * (d - x) / (d - c)


@njit(cache=True, error_model="numpy")
def _trap_moved(mod, a, b, c, d, h, s, x):
    """A trapezoid, plain (mod 0) or the union (1) / intersection (2) of its moves in [-s, s]:
    the same arithmetic as :func:`mf_value` for code 0, on scalars only. The inference loop
    calls this for the common sets: a call that passes arrays costs more than the MF itself
    (the arrays' reference counts are updated on every call)."""
    if mod == 0 or s == 0.0:
        return _trap(a, b, c, d, h, x)
    v1 = _trap(a, b, c, d, h, x - s)
    v2 = _trap(a, b, c, d, h, x + s)
    if mod == 1:
        if x - s <= c and x + s >= b:
            return h
        return max(v1, v2)
    return min(v1, v2)


@njit(cache=True, error_model="numpy")
def _plain(code, par, m, plx, ply, x):
    h = par[m, 4]
    if code == 0:
        return _trap(par[m, 0], par[m, 1], par[m, 2], par[m, 3], h, x)
    if code == 1:
        z = (x - par[m, 0]) / par[m, 1]
        return h * np.exp(-0.5 * z * z)
    if code == 3:  # two-sided Gaussian (MATLAB gauss2mf): left (s1, c1), right (s2, c2)
        v = h
        if x < par[m, 1]:
            z = (x - par[m, 1]) / par[m, 0]
            v = v * np.exp(-0.5 * z * z)
        if x > par[m, 3]:
            z = (x - par[m, 3]) / par[m, 2]
            v = v * np.exp(-0.5 * z * z)
        return v
    if code == 4:  # generalised bell (MATLAB gbellmf): 1 / (1 + |(x - c) / a|^(2b))
        z = abs((x - par[m, 2]) / par[m, 0])
        return h / (1.0 + z ** (2.0 * par[m, 1]))
    off = int(par[m, 0])
    cnt = int(par[m, 1])
    if x <= plx[off]:
        return ply[off]
    last = off + cnt - 1
    if x >= plx[last]:
        return ply[last]
    for i in range(off, last):
        if plx[i] <= x < plx[i + 1]:
            return ply[i] + (ply[i + 1] - ply[i]) * (x - plx[i]) / (plx[i + 1] - plx[i])
    return ply[last]


@njit(cache=True, error_model="numpy")
def _sweep(code, par, m, plx, ply, x, s, union):
    """max (union) or min (intersection) of the plain MF over centres moved by t in [-s, s]."""
    v1 = _plain(code, par, m, plx, ply, x - s)
    v2 = _plain(code, par, m, plx, ply, x + s)
    lo = x - s
    hi = x + s
    if union:
        v = max(v1, v2)
        if code == 0:
            if lo <= par[m, 2] and hi >= par[m, 1]:
                v = par[m, 4]
        elif code == 1:
            if lo <= par[m, 0] <= hi:
                v = par[m, 4]
        elif code == 3:  # unimodal: the core [c1, c2] (or the peak between) in the window
            if lo <= max(par[m, 1], par[m, 3]) and hi >= min(par[m, 1], par[m, 3]):
                v = max(v, _plain(code, par, m, plx, ply, min(max(par[m, 1], lo), hi)))
                v = max(v, _plain(code, par, m, plx, ply, min(max(par[m, 3], lo), hi)))
                if par[m, 1] <= par[m, 3]:
                    v = par[m, 4]
                else:
                    pk = ((par[m, 1] * par[m, 2] ** 2 + par[m, 3] * par[m, 0] ** 2)
                          / (par[m, 0] ** 2 + par[m, 2] ** 2))
                    v = max(v, _plain(code, par, m, plx, ply, min(max(pk, lo), hi)))
        elif code == 4:
            if lo <= par[m, 2] <= hi:
                v = par[m, 4]
        else:
            off = int(par[m, 0])
            for i in range(off, off + int(par[m, 1])):
                if lo <= plx[i] <= hi and ply[i] > v:
                    v = ply[i]
        return v
    v = min(v1, v2)
    if code == 2:
        off = int(par[m, 0])
        for i in range(off, off + int(par[m, 1])):
            if lo <= plx[i] <= hi and ply[i] < v:
                v = ply[i]
    return v


@njit(cache=True, error_model="numpy")
def mf_value(code, mod, par, m, plx, ply, x):
    """Membership of one (already clipped) input value ``x``."""
    if mod == 0:
        return _plain(code, par, m, plx, ply, x)
    if mod == 1 or mod == 2:
        s = par[m, 5]
        if s == 0.0:
            return _plain(code, par, m, plx, ply, x)
        return _sweep(code, par, m, plx, ply, x, s, mod == 1)
    # mod 3: lower MF from scale and lag of the plain (upper) MF
    u = _plain(code, par, m, plx, ply, x)
    scale = par[m, 5]
    if x < par[m, 8]:
        lag = par[m, 6]
    elif x > par[m, 9]:
        lag = par[m, 7]
    else:
        lag = 0.0
    if scale == 1.0 and lag == 0.0:
        return u
    h = par[m, 4]
    if h <= 0.0:
        return 0.0
    v = (u / h - lag) / (1.0 - lag)
    if v <= 0.0:
        return 0.0
    if v > 1.0:
        v = 1.0
    return scale * h * v


@njit(cache=True, error_model="numpy")
def mf_values(code, mod, par, plx, ply, xs):
    """Membership of every value of ``xs`` (no clipping): for plots, tests and output grids.
    ``par`` is one MF's parameter vector."""
    out = np.empty(xs.shape[0])
    p2 = par.reshape(1, par.shape[0])
    for i in range(xs.shape[0]):
        v = mf_value(code, mod, p2, np.int64(0), plx, ply, xs[i])
        out[i] = v if v >= TINY else 0.0  # subnormal memberships only add rounding noise
    return out


# ---------------------------------------------------------------------------------------------
# type-reduction over sorted points x[lo:hi] with lower weights l and upper weights u
@njit(cache=True, error_model="numpy")
def centroid(x, w, lo, hi):
    """sum(x w) / sum(w): the one T1 centroid every path uses.

    Four partial sums of each, point i going to partial i % 4 (a single running sum waits for
    its previous add at every point; four run side by side). The partial depends on the index
    itself, not on the distance from ``lo``, so widening the range by points of weight zero
    changes no bit of the result."""
    n0 = 0.0
    n1 = 0.0
    n2 = 0.0
    n3 = 0.0
    d0 = 0.0
    d1 = 0.0
    d2 = 0.0
    d3 = 0.0
    i = np.uint64(lo)
    top = np.uint64(hi)
    three = np.uint64(3)
    while i < top and (i & three) != 0:
        r = i & three
        if r == 1:
            n1 += x[i] * w[i]
            d1 += w[i]
        elif r == 2:
            n2 += x[i] * w[i]
            d2 += w[i]
        else:
            n3 += x[i] * w[i]
            d3 += w[i]
        i += np.uint64(1)
    while i + np.uint64(4) <= top:  # unsigned: no wraparound checks
        i1 = i + np.uint64(1)
        i2 = i + np.uint64(2)
        i3 = i + np.uint64(3)
        n0 += x[i] * w[i]
        n1 += x[i1] * w[i1]
        n2 += x[i2] * w[i2]
        n3 += x[i3] * w[i3]
        d0 += w[i]
        d1 += w[i1]
        d2 += w[i2]
        d3 += w[i3]
        i += np.uint64(4)
    if i < top:
        n0 += x[i] * w[i]
        d0 += w[i]
    if i + np.uint64(1) < top:
        n1 += x[i + np.uint64(1)] * w[i + np.uint64(1)]
        d1 += w[i + np.uint64(1)]
    if i + np.uint64(2) < top:
        n2 += x[i + np.uint64(2)] * w[i + np.uint64(2)]
        d2 += w[i + np.uint64(2)]
    return ((n0 + n1) + (n2 + n3)) / ((d0 + d1) + (d2 + d3))


@njit(cache=True, error_model="numpy")
def _sums(x, l, u, lo, hi):
    """(sum x u, sum u, sum x l, sum l) over [lo, hi), each in centroid's order of additions
    (point i into partial i % 4), so that sum x u / sum u is bit for bit centroid(x, u, lo, hi)
    and sum x l / sum l is centroid(x, l, lo, hi)."""
    a0 = a1 = a2 = a3 = 0.0
    b0 = b1 = b2 = b3 = 0.0
    c0 = c1 = c2 = c3 = 0.0
    e0 = e1 = e2 = e3 = 0.0
    i = np.uint64(lo)
    top = np.uint64(hi)
    three = np.uint64(3)
    while i < top and (i & three) != 0:
        r = i & three
        if r == 1:
            a1 += x[i] * u[i]
            b1 += u[i]
            c1 += x[i] * l[i]
            e1 += l[i]
        elif r == 2:
            a2 += x[i] * u[i]
            b2 += u[i]
            c2 += x[i] * l[i]
            e2 += l[i]
        else:
            a3 += x[i] * u[i]
            b3 += u[i]
            c3 += x[i] * l[i]
            e3 += l[i]
        i += np.uint64(1)
    while i + np.uint64(4) <= top:
        i1 = i + np.uint64(1)
        i2 = i + np.uint64(2)
        i3 = i + np.uint64(3)
        a0 += x[i] * u[i]
        a1 += x[i1] * u[i1]
        a2 += x[i2] * u[i2]
        a3 += x[i3] * u[i3]
        b0 += u[i]
        b1 += u[i1]
        b2 += u[i2]
        b3 += u[i3]
        c0 += x[i] * l[i]
        c1 += x[i1] * l[i1]
        c2 += x[i2] * l[i2]
        c3 += x[i3] * l[i3]
        e0 += l[i]
        e1 += l[i1]
        e2 += l[i2]
        e3 += l[i3]
        i += np.uint64(4)
    if i < top:
        a0 += x[i] * u[i]
        b0 += u[i]
        c0 += x[i] * l[i]
        e0 += l[i]
    if i + np.uint64(1) < top:
        j = i + np.uint64(1)
        a1 += x[j] * u[j]
        b1 += u[j]
        c1 += x[j] * l[j]
        e1 += l[j]
    if i + np.uint64(2) < top:
        j = i + np.uint64(2)
        a2 += x[j] * u[j]
        b2 += u[j]
        c2 += x[j] * l[j]
        e2 += l[j]
    return (((a0 + a1) + (a2 + a3)), ((b0 + b1) + (b2 + b3)), ((c0 + c1) + (c2 + c3)),
            ((e0 + e1) + (e2 + e3)))


@njit(cache=True, error_model="numpy")
def _switch_sums(x, l, u, lo, hi, k, left_upper):
    """Numerator and denominator with weights u at i <= k and l above (left_upper), or the
    reverse."""
    num = 0.0
    den = 0.0
    left = l
    right = u
    if left_upper:
        left = u
        right = l
    mid = min(max(k + 1, lo), hi)
    for i in range(lo, mid):  # two loops in the order of one: no test per point
        num += x[i] * left[i]
        den += left[i]
    for i in range(mid, hi):
        num += x[i] * right[i]
        den += right[i]
    return num, den


@njit(cache=True, error_model="numpy")
def _find_switch(x, lo, hi, y):
    """Largest k in [lo, hi - 2] with x[k] <= y (lo if none)."""
    k = lo
    for i in range(lo, hi - 1):
        if x[i] <= y:
            k = i
        else:
            break
    return k


@njit(cache=True, error_model="numpy")
def _exact(x, l, u, lo, hi, cu, sxl, sl):
    """Min (yl) and max (yr) over every switch point, by running sums: yl's candidates start
    from all-lower weights and switch points to upper from the left, yr's from the right.

    With l <= u and x sorted, each chain's candidates fall and then never fall again: adding
    point i (weight u - l >= 0) moves the centroid towards x[i], so once x[i] is not below
    the current centroid (yl; not above it for yr) no later point can improve it. Each chain
    stops there, and compares by cross-multiplying (x[i] * den vs num, den > 0): one division
    per chain instead of one per point. The two chains are :func:`_chain_up` and
    :func:`_chain_down` written out: calling them (and a helper for the l == u check) made a
    centre-of-sets inference 0.35 -> 0.43 us (a call passing arrays updates their reference
    counts and is not inlined)."""
    nf = sxl
    df = sl
    i = np.uint64(lo)
    top = np.uint64(hi)
    while i < top:
        if df > 0.0 and x[i] * df >= nf:
            break
        d = u[i] - l[i]
        nf += x[i] * d
        df += d
        i += np.uint64(1)
    yl = nf / df if df > 0.0 else cu
    nb = sxl
    db = sl
    k = np.uint64(hi)
    bottom = np.uint64(lo)
    while k > bottom:
        j = k - np.uint64(1)
        if db > 0.0 and x[j] * db <= nb:
            break
        d = u[j] - l[j]
        nb += x[j] * d
        db += d
        k = j
    yr = nb / db if db > 0.0 else cu
    if cu < yl:
        yl = cu
    if cu > yr:
        yr = cu
    return yl, yr


@njit(cache=True, error_model="numpy")
def _chain_up(x, l, u, lo, hi, nf, df):
    """yl's chain of :func:`_exact` (the same loop) from the sums (nf, df) of all-lower
    weights, for :func:`_exact_end`."""
    i = np.uint64(lo)
    top = np.uint64(hi)
    while i < top:
        if df > 0.0 and x[i] * df >= nf:
            break
        d = u[i] - l[i]
        nf += x[i] * d
        df += d
        i += np.uint64(1)
    return nf, df


@njit(cache=True, error_model="numpy")
def _chain_down(x, l, u, lo, hi, nb, db):
    """yr's chain of :func:`_exact` (the same loop), from the right."""
    k = np.uint64(hi)
    bottom = np.uint64(lo)
    while k > bottom:
        j = k - np.uint64(1)
        if db > 0.0 and x[j] * db <= nb:
            break
        d = u[j] - l[j]
        nb += x[j] * d
        db += d
        k = j
    return nb, db


@njit(cache=True, error_model="numpy")
def _exact_end(x, l, u, lo, hi, right):
    """yr (``right``) or yl of ``reduce_interval(x, l, u, lo, hi, ALG_EXACT, out)``, bit for
    bit, computing that end only: centre of sets with IT2 consequents takes yl from the
    consequents' left ends and yr from their right ends, a reduction each of which one end is
    used."""
    same = True
    for i in range(np.uint64(lo), np.uint64(hi)):
        if l[i] != u[i]:
            same = False
            break
    if same:
        return centroid(x, u, lo, hi)
    if hi - lo == 1:
        return x[lo]
    sxu, su, sxl, sl = _sums(x, l, u, lo, hi)
    cu = sxu / su
    if right:
        nb, db = _chain_down(x, l, u, lo, hi, sxl, sl)
        yr = nb / db if db > 0.0 else cu
        return cu if cu > yr else yr
    nf, df = _chain_up(x, l, u, lo, hi, sxl, sl)
    yl = nf / df if df > 0.0 else cu
    return cu if cu < yl else yl


@njit(cache=True, error_model="numpy")
def _polish(x, l, u, lo, hi, k, right, y, num0, den0):
    """Local check around a converged switch point k: step to a neighbour while that improves
    y (min for yl, max for yr). Steps across points with u == l change nothing and are free,
    so plateaus are crossed. The true objective is quasi-convex in k; this repairs stops that
    rounding made at a tie (y == x[k] to the last bits) or on a plateau of absorbed tiny
    weights. ``num0, den0`` are the sums taken afresh at k (``_switch_sums``); they are updated
    by one point per step, recomputed afresh whenever the updates since the sums were last taken
    afresh have removed more than half the denominator (no bad cancellation, also not from many
    small steps: walking down a Gaussian's tail removes a fifth of it per point)."""
    for step in (-1, 1):
        kk = k
        num = num0
        den = den0
        den_fresh = den0
        moved = False
        for _ in range(hi - lo + 1):
            kn = kk + step
            if kn < lo - 1 or kn > hi - 1:
                break
            p = kn if step > 0 else kk  # the point whose weight switches
            d = u[p] - l[p]
            if d == 0.0:
                kk = kn
                continue
            # yl (left upper): moving right puts p on u (+d); yr (left lower): on l (-d)
            sgn = 1.0 if (step > 0) != right else -1.0
            nn = num + sgn * x[p] * d
            dn = den + sgn * d
            if sgn < 0.0 and dn < 0.5 * den_fresh:
                nn, dn = _switch_sums(x, l, u, lo, hi, kn, not right)
                den_fresh = dn
            if dn <= 0.0:
                break
            yn = nn / dn
            if (right and yn > y) or (not right and yn < y):
                y = yn
                kk = kn
                num = nn
                den = dn
                moved = True
            else:
                break
        if moved:
            break
    return y


@njit(cache=True, error_model="numpy")
def _km_side_fresh(x, l, u, lo, hi, cu, right):
    """KM as Karnik and Mendel state it: every iteration takes its sums afresh."""
    # start from the midpoint weights
    num = 0.0
    den = 0.0
    for i in range(lo, hi):
        th = 0.5 * (l[i] + u[i])
        num += x[i] * th
        den += th
    if den <= 0.0:
        return cu
    y = num / den
    k = -1
    k_prev = -1
    best = np.nan
    for _ in range(hi - lo + 2):
        kn = _find_switch(x, lo, hi, y)
        if kn == k:
            break
        if kn == k_prev:  # a 2-cycle between tied switch points: keep the better
            best = y
        k_prev = k
        k = kn
        num, den = _switch_sums(x, l, u, lo, hi, k, not right)
        if den <= 0.0:
            y = cu
            break
        y = num / den
        if best == best:  # not NaN: the cycle is closed
            if (right and best > y) or (not right and best < y):
                y = best
            break
    if k >= lo:
        num, den = _switch_sums(x, l, u, lo, hi, k, not right)
        y = _polish(x, l, u, lo, hi, k, right, y, num, den)
    return y



@njit(cache=True, error_model="numpy")
def _walk_switch(x, lo, hi, y, k):
    """``_find_switch(x, lo, hi, y)`` found by walking from the switch point k (x sorted):
    the cost is the distance moved, not the distance from ``lo``."""
    if x[k] <= y:
        while k + 1 <= hi - 2 and x[k + 1] <= y:
            k += 1
        return k
    while k > lo and x[k] > y:
        k -= 1
    return k


@njit(cache=True, error_model="numpy")
def _km_side(x, l, u, lo, hi, cu, right):
    """Karnik-Mendel for one end (yl, or yr with ``right``), in O(n) plus the points moved.

    The iterations take their sums by updating the last ones by the points whose weight
    switched, and look for each next switch point from the last one. The switch point they
    converge to is then checked with sums taken afresh: if it is a fixed point of KM with
    those, the answer is what :func:`_km_side_fresh` (every iteration's sums afresh) gives,
    bit for bit; otherwise (ties of y and a point, cancellation) that function is run."""
    num = 0.0
    den = 0.0
    for i in range(lo, hi):
        th = 0.5 * (l[i] + u[i])
        num += x[i] * th
        den += th
    if den <= 0.0:
        return cu
    k = _find_switch(x, lo, hi, num / den)
    num, den = _switch_sums(x, l, u, lo, hi, k, not right)
    if den > 0.0:
        y = num / den
        k_prev = -1
        for _ in range(hi - lo + 2):
            kn = _walk_switch(x, lo, hi, y, k)
            if kn == k or kn == k_prev:
                break
            a = 0.0
            b = 0.0
            for i in range(min(k, kn) + 1, max(k, kn) + 1):
                a += x[i] * (u[i] - l[i])
                b += u[i] - l[i]
            # yl (upper weights left of k): moving k right puts points on u; yr: on l
            if (kn > k) != right:
                num += a
                den += b
            else:
                num -= a
                den -= b
            k_prev = k
            k = kn
            if den <= 0.0:
                break
            y = num / den
        num, den = _switch_sums(x, l, u, lo, hi, k, not right)
        if den > 0.0:
            y = num / den
            if _walk_switch(x, lo, hi, y, k) == k:
                return _polish(x, l, u, lo, hi, k, right, y, num, den)
    return _km_side_fresh(x, l, u, lo, hi, cu, right)


@njit(cache=True, error_model="numpy")
def _ekm_side(x, l, u, lo, hi, cu, right):
    n = hi - lo
    if right:
        k = lo + int(np.round(n / 1.7)) - 1
    else:
        k = lo + int(np.round(n / 2.4)) - 1
    k = min(max(k, lo), hi - 2)
    num, den = _switch_sums(x, l, u, lo, hi, k, not right)
    if den <= 0.0:
        return cu
    y = num / den
    k_prev = -1
    for _ in range(2 * n + 4):
        kn = _find_switch(x, lo, hi, y)  # 0-based, like k
        if kn == k or kn == k_prev:  # converged, or a 2-cycle between tied switch points
            break
        if kn > k:
            a = 0.0
            b = 0.0
            for i in range(k + 1, kn + 1):
                a += x[i] * (u[i] - l[i])
                b += u[i] - l[i]
        else:
            a = 0.0
            b = 0.0
            for i in range(kn + 1, k + 1):
                a -= x[i] * (u[i] - l[i])
                b -= u[i] - l[i]
        if right:  # points k+1..kn move from u to l (or back)
            num -= a
            den -= b
        else:
            num += a
            den += b
        k_prev = k
        k = kn
        if den <= 0.0:
            break
        y = num / den
    # the running updates can cancel badly when den shrinks: the answer is recomputed afresh
    # at the final switch point (and at its 2-cycle partner, keeping the better)
    num_k, den_k = _switch_sums(x, l, u, lo, hi, k, not right)
    y = num_k / den_k if den_k > 0.0 else cu
    if k_prev >= lo:
        num, den = _switch_sums(x, l, u, lo, hi, k_prev, not right)
        if den > 0.0:
            y2 = num / den
            if (right and y2 > y) or (not right and y2 < y):
                # the partner is better: the local check starts there, from its own sums
                # (it started at k with k's sums, so one step never beat y2 and it stopped)
                y = y2
                k = k_prev
                num_k = num
                den_k = den
    return _polish(x, l, u, lo, hi, k, right, y, num_k, den_k)


@njit(cache=True, error_model="numpy")
def _eiasc(x, l, u, lo, hi, sxl, sl):
    num = sxl
    den = sl
    yl = np.nan
    for k in range(lo, hi):
        num += x[k] * (u[k] - l[k])
        den += u[k] - l[k]
        if den > 0.0:
            yl = num / den
            if k == hi - 1 or yl <= x[k + 1]:
                break
    num = sxl
    den = sl
    yr = np.nan
    for k in range(hi - 1, lo - 1, -1):
        num += x[k] * (u[k] - l[k])
        den += u[k] - l[k]
        if den > 0.0:
            yr = num / den
            if k == lo or yr >= x[k - 1]:
                break
    return yl, yr


@njit(cache=True, error_model="numpy")
def _wu_mendel(x, l, u, lo, hi, cu, sxl, sl):
    x1 = x[lo]
    xm = x[hi - 1]
    if sl <= 0.0:
        return x1, xm
    su = 0.0
    for i in range(lo, hi):
        su += u[i]
    c0 = sxl / sl
    yl_out = min(c0, cu)  # outer (upper) bound of yl
    yr_in = max(c0, cu)  # inner (lower) bound of yr: a max (pyit2fls takes a min here)
    spread = 0.0
    la = 0.0  # sum l (x - x1)
    ub = 0.0  # sum u (xm - x)
    ua = 0.0  # sum u (x - x1)
    lb = 0.0  # sum l (xm - x)
    for i in range(lo, hi):
        spread += u[i] - l[i]
        la += l[i] * (x[i] - x1)
        ub += u[i] * (xm - x[i])
        ua += u[i] * (x[i] - x1)
        lb += l[i] * (xm - x[i])
    # dl = spread / (su sl) * la ub / (la + ub) (and dr alike); when every firing is tiny the
    # plain products underflow, and the same value is then taken as products of O(1) ratios
    # (the bounds are invariant to scaling the weights)
    p = su * sl
    ok = p >= TINY
    tl = 0.0
    if la + ub > 0.0:
        q = la * ub
        ok = ok and (q >= TINY or la == 0.0 or ub == 0.0)
        tl = q / (la + ub)
    tr = 0.0
    if ua + lb > 0.0:
        q = ua * lb
        ok = ok and (q >= TINY or ua == 0.0 or lb == 0.0)
        tr = q / (ua + lb)
    if ok:
        factor = spread / p
        dl = factor * tl
        dr = factor * tr
    else:
        f = spread / su
        dl = 0.0
        if la + ub > 0.0:
            dl = f * (la / sl) * (ub / (la + ub))
        dr = 0.0
        if ua + lb > 0.0:
            dr = f * (lb / sl) * (ua / (ua + lb))
    # the true yl, yr lie in [x1, xm]: clipping the outer bounds there keeps them bounds
    yl_in = max(yl_out - dl, x1)
    yr_out = min(yr_in + dr, xm)
    return 0.5 * (yl_out + yl_in), 0.5 * (yr_in + yr_out)


@njit(cache=True, error_model="numpy")
def reduce_interval(x, l, u, lo, hi, alg, out, general):
    """Type-reduce the IT2 set (l, u) over sorted points x[lo:hi]; write y, yl, yr to out
    (``general`` None: only ALG_EXACT is compiled, and alg is not read).

    ``u`` must be > 0 somewhere in the range. If l == u over the whole range the answer is the
    T1 centroid of u, for every algorithm (same arithmetic as the T1 path)."""
    same = True
    for i in range(np.uint64(lo), np.uint64(hi)):
        if l[i] != u[i]:
            same = False
            break
    if same:
        cu = centroid(x, u, lo, hi)
        out[0] = cu
        if alg == ALG_NT or alg == ALG_BMM:
            out[1] = np.nan
            out[2] = np.nan
        else:
            out[1] = cu
            out[2] = cu
        return
    if hi - lo == 1:
        out[0] = x[lo]
        out[1] = x[lo]
        out[2] = x[lo]
        if alg == ALG_NT or alg == ALG_BMM:
            out[1] = np.nan
            out[2] = np.nan
        return
    sxu, su, sxl, sl = _sums(x, l, u, lo, hi)
    cu = sxu / su
    if general is None:
        yl, yr = _exact(x, l, u, lo, hi, cu, sxl, sl)
    elif alg == ALG_NT:
        num = 0.0
        den = 0.0
        for i in range(np.uint64(lo), np.uint64(hi)):
            num += x[i] * (l[i] + u[i])
            den += l[i] + u[i]
        out[0] = num / den
        out[1] = np.nan
        out[2] = np.nan
        return
    elif alg == ALG_BMM:
        if sl > 0.0:
            out[0] = 0.5 * (sxl / sl) + 0.5 * cu
        else:
            out[0] = cu
        out[1] = np.nan
        out[2] = np.nan
        return
    elif alg == ALG_EXACT:
        yl, yr = _exact(x, l, u, lo, hi, cu, sxl, sl)
    elif alg == ALG_KM:
        yl = _km_side(x, l, u, lo, hi, cu, np.bool_(False))
        yr = _km_side(x, l, u, lo, hi, cu, np.bool_(True))
    elif alg == ALG_EKM:
        yl = _ekm_side(x, l, u, lo, hi, cu, np.bool_(False))
        yr = _ekm_side(x, l, u, lo, hi, cu, np.bool_(True))
    elif alg == ALG_EIASC:
        yl, yr = _eiasc(x, l, u, lo, hi, sxl, sl)
    else:
        yl, yr = _wu_mendel(x, l, u, lo, hi, cu, sxl, sl)
    # the true yl <= centroid(u) <= yr: keep rounding from crossing them over
    if yl > cu:
        yl = cu
    if yr < cu:
        yr = cu
    out[0] = 0.5 * (yl + yr)
    out[1] = yl
    out[2] = yr


# ---------------------------------------------------------------------------------------------
# exact type-reduction of an aggregated set in pieces (centroid form, type-1 consequents)
@njit(cache=True, error_model="numpy", no_cpython_wrapper=True)
def _up(c, r, a, b, f, g, strict):
    """First i in [a, b) with c[0, r, i] >= f (> f if ``strict``), non-decreasing there (b if
    none), walked from the guess g (for a straight edge the guess is a point off at most)."""
    g = min(max(g, a), b)
    while g > a and (c[0, r, g - 1] > f or (not strict and c[0, r, g - 1] == f)):
        g -= 1
    while g < b and not (c[0, r, g] > f or (not strict and c[0, r, g] == f)):
        g += 1
    return g


@njit(cache=True, error_model="numpy", no_cpython_wrapper=True)
def _down(c, r, a, b, f, g):
    """First i in [a, b) with c[0, r, i] < f, non-increasing there (b if none), from the guess
    g (as :func:`_up`)."""
    g = min(max(g, a), b)
    while g > a and c[0, r, g - 1] < f:
        g -= 1
    while g < b and c[0, r, g] >= f:
        g += 1
    return g


@njit(cache=True, error_model="numpy", no_cpython_wrapper=True)
def _cross_prod(c, p, fp, k, fk, a, b):
    """First i in [a, b) with fk ck[i] > fp cp[i] (p does not rise there, k does not fall; b if
    none): bisection."""
    n = b - a
    if n <= 0:
        return b
    base = a
    while n > 1:
        half = n >> 1
        m = base + half
        base = m if fk * c[0, k, m] <= fp * c[0, p, m] else base
        n -= half
    return base + 1 if fk * c[0, k, base] <= fp * c[0, p, base] else base


@njit(cache=True, error_model="numpy")
def _pieces(f, cg, ci, slope, imp_prod, lo, hi, iw, pw, r):
    """The aggregated set max_k min(f_k, c_k) (or max_k f_k c_k) over [lo, hi) as pieces: piece
    j covers [pa[j], pa[j + 1]) (pa[n] = hi) and there equals pv[j] * c_pk[j] (pk = K: the
    constant pv[j]; pv = 0: a gap; pa, pk are rows 2 r, 2 r + 1 of iw, pv row r of pw). Needs
    the consequents' structure that the compiled system checked: each unimodal on the grid (or
    zero on it: skipped), sorted by support (start, then end), and wherever two overlap the
    earlier one does not rise and the later one does not fall (then once a later set is above
    an earlier one it stays so, and the sets that make up the maximum come in that order: for
    the current set, the later set that rises above it first takes over there). ``cg`` is
    the kernel's packed cgrid (c_k = cg[0, k]), ``ci`` its cons_int (slo, shi, -, -, peak,
    sorder, cross: ci[6, q] is where the unclipped set ci[5, q + 1] rises above ci[5, q]);
    ``slope``: points per unit of membership on each set's rising (0) and falling (1) edge,
    for the guesses (from the support's start and from its end). Returns the number of
    pieces."""
    n_k = ci.shape[1]
    ra = 2 * r
    rk = 2 * r + 1
    n = 0
    pos = lo
    carry_q = -1  # the set that takes over from the current one, and where
    carry_t = 0
    for q in range(n_k):
        k = ci[5, q]
        fk = f[k]
        if fk <= 0.0:
            continue
        a = ci[0, k]
        b = ci[1, k]
        if carry_q == q:
            a = carry_t
        elif carry_q > q or a < pos or b <= a:  # below the sets before or after it, or zero
            continue
        pe = ci[4, k]
        end = b
        carry_q = n_k
        q2 = q + 1
        while q2 < n_k:
            k2 = ci[5, q2]
            a2 = ci[0, k2]
            if a2 >= end:
                break
            f2 = f[k2]
            if f2 > 0.0 and ci[1, k2] > a2:
                # the overlap [a2, b): where does k2 rise above k?
                if imp_prod:
                    t = _cross_prod(cg, k, fk, k2, f2, a2, b)
                else:
                    # min(f2, c2) > min(fk, ck) iff (f2 > fk or ck < f2) and (c2 > fk or
                    # c2 > ck): each holds from some point on, the whole from the later
                    if f2 > fk:
                        ta = a2
                    else:
                        g = b - 1 - np.int64((f2 - cg[0, k, b - 1]) * slope[1, k])
                        ta = _down(cg, k, a2, b, f2, g)
                    g = a2 + np.int64((fk - cg[0, k2, a2]) * slope[0, k2])
                    tb = _up(cg, k2, a2, b, fk, g, np.bool_(True))
                    tc = ci[6, q] if q2 == q + 1 else _cross_prod(cg, k, 1.0, k2, 1.0, a2, b)
                    if tc < tb:
                        tb = tc
                    t = ta if ta > tb else tb
                # (t == b: never above k on the overlap, above it after b if it lasts longer)
                if t < b or ci[1, k2] > b:
                    if t < a:
                        t = a
                    if t < end or carry_q == n_k:  # (a tie: the earlier set, then the later)
                        end = t
                        carry_q = q2
            q2 += 1
        if carry_q == n_k:  # none: the next set that fired and ends after k
            carry_q = -1
        carry_t = end
        if a >= end:
            continue
        if a > pos:  # a gap: no set fired here
            iw[ra, n] = pos
            iw[rk, n] = n_k
            pw[r, n] = 0.0
            n += 1
        top = cg[0, k, pe]
        if imp_prod or fk >= top:
            iw[ra, n] = a
            iw[rk, n] = k
            pw[r, n] = fk if imp_prod else 1.0
            n += 1
        else:  # c_k below f_k, the plateau f_k on [r0, r1), c_k again
            a0 = ci[0, k]
            g = a0 + np.int64((fk - cg[0, k, a0]) * slope[0, k])
            r0 = _up(cg, k, a0, pe, fk, g, np.bool_(False))
            g = b - 1 - np.int64((fk - cg[0, k, b - 1]) * slope[1, k])
            r1 = _down(cg, k, pe + 1, b, fk, g)
            if a < r0:
                iw[ra, n] = a
                iw[rk, n] = k
                pw[r, n] = 1.0
                n += 1
            s = max(a, r0)
            if s < min(r1, end):
                iw[ra, n] = s
                iw[rk, n] = n_k
                pw[r, n] = fk
                n += 1
            s = max(a, r1)
            if s < end:
                iw[ra, n] = s
                iw[rk, n] = k
                pw[r, n] = 1.0
                n += 1
        pos = end
    if pos < hi:
        iw[ra, n] = pos
        iw[rk, n] = n_k
        pw[r, n] = 0.0
        n += 1
    iw[ra, n] = hi
    return n


@njit(cache=True, error_model="numpy")
def _piece_sums(pre, iw, pw, r, n):
    """Per piece j of set r (rows of iw and pw as :func:`_pieces`), the sums of w and of x w
    over [lo, pa[j]) (rows 2 + 4 r, 3 + 4 r of pw; j = 0..n, so column n is the whole set)
    and over [pa[j], hi) (rows 4 + 4 r, 5 + 4 r). ``pre`` (the packed cgrid) holds each
    prefix sum as a pair (pre[2] + pre[3] of w, pre[4] + pre[5] of x w): a range's sum is
    then accurate to its own size, not to the size of the prefix sums it is taken from. With
    IT2 consequents (``pre`` of 10 rows) the lower set's (r = 1) are pre[6:10], of the lower
    MFs."""
    ra = 2 * r
    rk = 2 * r + 1
    o = 2 + 4 * r
    p = 2 + 4 * r if pre.shape[0] > 6 else 2
    for j in range(n):  # each piece's sums, into the rows of the sums after it
        k = iw[rk, j]
        a = iw[ra, j]
        b = iw[ra, j + 1]
        v = pw[r, j]
        pw[o + 2, j] = v * ((pre[p, k, b] - pre[p, k, a]) + (pre[p + 1, k, b] - pre[p + 1, k, a]))
        pw[o + 3, j] = v * ((pre[p + 2, k, b] - pre[p + 2, k, a])
                            + (pre[p + 3, k, b] - pre[p + 3, k, a]))
    s0 = 0.0
    s1 = 0.0
    for j in range(n):
        pw[o, j] = s0
        pw[o + 1, j] = s1
        s0 = s0 + pw[o + 2, j]
        s1 = s1 + pw[o + 3, j]
    pw[o, n] = s0
    pw[o + 1, n] = s1
    s0 = 0.0
    s1 = 0.0
    pw[o + 2, n] = 0.0
    pw[o + 3, n] = 0.0
    for j in range(n - 1, -1, -1):
        s0 = s0 + pw[o + 2, j]
        s1 = s1 + pw[o + 3, j]
        pw[o + 2, j] = s0
        pw[o + 3, j] = s1


@njit(cache=True, error_model="numpy", no_cpython_wrapper=True)
def _switched(pre, iw, pw, nu, nl, s, ju, jl, right, sl0, sl1):
    """(piece of u, piece of l, D, N) at switch point s: points i < s on the upper set and the
    rest on the lower (yl), or i >= s on the upper (``right``, yr); the pieces are walked to
    the ones holding s from the given ones. yl's sums are taken from the left, yr's from the
    right, so each is accurate to the weights it adds. (l's prefix sums: pre[6:10] if ``pre``
    has them, as :func:`_piece_sums`.)"""
    pl = 6 if pre.shape[0] > 6 else 2
    while ju + 1 < nu and iw[0, ju + 1] <= s:
        ju += 1
    while ju > 0 and iw[0, ju] > s:
        ju -= 1
    while jl + 1 < nl and iw[2, jl + 1] <= s:
        jl += 1
    while jl > 0 and iw[2, jl] > s:
        jl -= 1
    # the sums over [lo, s) (yl) or [s, hi) (yr): the pieces' sums before (after) the piece
    # holding s, and the part of that piece, [its start, s) or [s, its end)
    e0 = e1 = g0 = g1 = 0.0
    for t in range(2):
        j = ju if t == 0 else jl
        row = 2 * t
        k = iw[row + 1, j]
        v = pw[t, j]
        p = 2 if t == 0 else pl
        if right:
            c0 = pw[4 + 4 * t, j + 1]
            c1 = pw[5 + 4 * t, j + 1]
            a = s
            b = iw[row, j + 1]
        else:
            c0 = pw[2 + 4 * t, j]
            c1 = pw[3 + 4 * t, j]
            a = iw[row, j]
            b = s
        h0 = c0 + v * ((pre[p, k, b] - pre[p, k, a]) + (pre[p + 1, k, b] - pre[p + 1, k, a]))
        h1 = c1 + v * ((pre[p + 2, k, b] - pre[p + 2, k, a])
                       + (pre[p + 3, k, b] - pre[p + 3, k, a]))
        if t == 0:
            e0 = h0
            e1 = h1
        else:
            g0 = h0
            g1 = h1
    return ju, jl, sl0 + (e0 - g0), sl1 + (e1 - g1)


@njit(cache=True, error_model="numpy")
def _seg_end(x, pre, iw, pw, nu, nl, lo, hi, x0, idx, right):
    """yl (or yr, ``right``) of :func:`_exact` over the pieces (iw, pw: as :func:`_pieces` and
    :func:`_piece_sums` fill them, u's pieces set 0, l's set 1): the switch point where
    _exact's chain stops, found by Karnik-Mendel steps (the sums at a switch point are O(1)
    from the prefix sums, and the point where x crosses y is located on the evenly spaced grid)
    and then checked against the chain's stopping condition, which holds from the switch point
    on (yl) or up to it (yr) and fails before (after) it: the point is moved until it holds
    there and not at the point before (after)."""
    su0 = pw[2, nu]
    su1 = pw[3, nu]
    sl0 = pw[6, nl]
    sl1 = pw[7, nl]
    yu = su1 / su0
    y = (su1 + sl1) / (su0 + sl0)
    ju = np.int64(0)
    jl = np.int64(0)
    s = lo
    for it in range(hi - lo + 2):
        t = min(max(np.int64((y - x0) * idx) + 1, lo), hi)  # the first point above y
        while t > lo and x[t - 1] > y:
            t -= 1
        while t < hi and x[t] <= y:
            t += 1
        if t == s and it > 0:
            break
        s = t
        ju, jl, d, num = _switched(pre, iw, pw, nu, nl, s, ju, jl, right, sl0, sl1)
        if d <= 0.0:
            break
        y = num / d
    # yl: the first s with s == hi or x[s] D(s) >= N(s); yr: the last with s == lo or
    # x[s - 1] D(s) <= N(s). At s, then at its neighbour on the side where it fails
    step = 1 if right else -1
    q = s
    d = 0.0
    num = 0.0
    holds = True
    for _ in range(2 * (hi - lo) + 4):
        ju, jl, d2, n2 = _switched(pre, iw, pw, nu, nl, q, ju, jl, right, sl0, sl1)
        if right:
            ok = q == lo or (d2 > 0.0 and x[q - 1] * d2 <= n2)
            edge = q == hi
        else:
            ok = q == hi or (d2 > 0.0 and x[q] * d2 >= n2)
            edge = q == lo
        if q == s:
            d = d2
            num = n2
            holds = ok
            if not ok:  # move s away from the side where it fails
                s -= step
                q = s
                continue
            if edge:
                break
            q = s + step
        else:  # the neighbour: if it holds there too, s moves to it
            if not ok:
                break
            s = q
            d = d2
            num = n2
            if (q == hi) if right else (q == lo):
                break
            q = s + step
    y = num / d if (holds and d > 0.0) else yu
    if right:
        return yu if yu > y else y
    return yu if yu < y else y


# ---------------------------------------------------------------------------------------------
# the whole inference
@njit(cache=True, error_model="numpy")
def infer(
    xin,  # (n, n_inputs) float64
    form, alg, no_fire,
    general,  # None: the centroid form with exact type-reduction only (GENERAL: any)
    out_y, out_yl, out_yr,
    # the system (fixed per compiled system: packed into few arrays, because each argument
    # costs the call ~65 ns to check and unpack, more than a row's inference)
    universe,  # (2, n_inputs): the universes' lower and upper ends
    sets,  # (5, M) int, per antecedent set: input index, upper code, upper mod, lower code,
    #        lower mod
    par,  # (2, M, 10): upper and lower MF parameters
    pl,  # (2, P): piecewise-linear points x, y
    ante,  # (R, n_inputs) int: antecedent set index, -1 = not used
    weight,  # (R,)
    cons,  # (R,) consequent index
    grid,  # (N,) output points
    cgrid,  # (6, K + 1, N + 1), (10, ...) with IT2 consequents: consequent upper MFs on the
    #         grid (cgrid[0, k, :N]), the lower MFs (cgrid[1]: used with IT2 consequents; for
    #         type-1 consequents a copy of the upper), and for the exact centroid by pieces
    #         (flags[4]) prefix sums over the grid as pairs hi + lo: cgrid[2 + h, k, i] of
    #         each consequent's upper MF (sum of cgrid[0, k, :i]), cgrid[4 + h, k, i] of x
    #         times it; row K is the constant 1 (cgrid[2, K, i] = i, cgrid[4 + h, K, i] the
    #         sum of grid[:i]); with IT2 consequents cgrid[6:10] the same of the lower MFs
    cons_int,  # (7, K) int, (14, K) with IT2 consequents: support [slo, shi) of each
    #            consequent's upper MF on the grid, the consequents sorted by their
    #            centroid's left end (corder) and by its right end (corder_r), each one's peak
    #            on the grid (first maximum), the consequents sorted by their support
    #            (sorder), where each rises above the one before it (cross); rows 7:14 the
    #            same of the lower MFs
    ccent,  # (2, K): the consequents' centroids, left and right ends (centre of sets; equal
    #         for type-1 consequents); centroid form: the MFs' edge slopes for the pieces'
    #         guesses, (4, K) with IT2 consequents (the lower MFs' in rows 2:4)
    flags,  # (5,) int: is_t1 (every input set type-1), and_prod, imp_prod, cons_t2 (IT2
    #         consequents), pieces (the exact centroid may take its sums from the prefix
    #         sums: 1 both sets of the upper MFs, 2 the lower set of the lower MFs)
):
    par_u = par[0]
    par_l = par[1]
    plx = pl[0]
    ply = pl[1]
    cgrid_l = cgrid[1]
    cgrid_u = cgrid[0]
    is_t1 = flags[0] != 0
    and_prod = flags[1] != 0
    imp_prod = flags[2] != 0
    cons_t2 = flags[3] != 0
    pieces = flags[4] != 0 and form == FORM_CENTROID and alg == ALG_EXACT
    n = xin.shape[0]
    n_in = xin.shape[1]
    m_sets = sets.shape[1]
    n_rules = ante.shape[0]
    k_cons = cons_int.shape[1]
    n_grid = grid.shape[0]
    # the aggregated sets, and one allocation for the small scratch arrays (each allocation
    # costs ~70 ns: a one-row call made fifteen) and, when they are used, the pieces' arrays
    # (exact centroid by pieces); agg_u, agg_l are zeroed per row over the range they use
    n_p = 4 * k_cons + 3
    n_small = 2 * m_sets + 8 * k_cons + 6 + n_in
    m_p = n_p if pieces else 0
    g8 = (n_grid + 7) // 8 * 8
    work = np.empty(2 * g8 + n_small + 14 * m_p)
    agg_u = work[0:n_grid]
    agg_l = work[g8:g8 + n_grid]
    work = work[2 * g8:]
    mu_u = work[0:m_sets]
    mu_l = work[m_sets:2 * m_sets]
    o = 2 * m_sets
    fu = work[o:o + k_cons]
    fl = work[o + k_cons:o + 2 * k_cons]
    pts = work[o + 2 * k_cons:o + 3 * k_cons]
    pts_r = work[o + 3 * k_cons:o + 4 * k_cons]
    wl_r = work[o + 4 * k_cons:o + 5 * k_cons]
    wu_r = work[o + 5 * k_cons:o + 6 * k_cons]
    wl = work[o + 6 * k_cons:o + 7 * k_cons]
    wu = work[o + 7 * k_cons:o + 8 * k_cons]
    o += 8 * k_cons
    res = work[o:o + 3]
    res_r = work[o + 3:o + 6]
    xr = work[o + 6:o + 6 + n_in]
    pwork = ccent  # (placeholders of the right types: making a view costs ~25 ns a call)
    iwork = cons_int
    # the lower set's pieces: of the upper MFs, or (flags[4] == 2, IT2 consequents whose lower
    # MFs have the structure too) of the lower MFs cgrid[1], their supports, peaks, order and
    # crossings cons_int[7:14], their slopes ccent[2:4] and prefix sums cgrid[6:10]
    own_l = pieces and flags[4] == 2
    cg_l = cgrid
    ci_l = cons_int
    sl_l = ccent
    if pieces:
        pwork = work[n_small:n_small + 10 * m_p].reshape((10, m_p))
        iwork = work[n_small + 10 * m_p:n_small + 14 * m_p].view(np.int64).reshape((4, m_p))
        if own_l:
            cg_l = cgrid[1:]
            ci_l = cons_int[7:]
            sl_l = ccent[2:]
    x0 = grid[0]
    idx = (n_grid - 1) / (grid[n_grid - 1] - grid[0]) if n_grid > 1 else 0.0
    for row in range(n):
        bad = False
        for j in range(n_in):
            v = xin[row, j]
            if np.isnan(v):
                bad = True
            elif v < universe[0, j]:
                v = universe[0, j]
            elif v > universe[1, j]:
                v = universe[1, j]
            xr[j] = v
        if bad:
            out_y[row] = np.nan
            out_yl[row] = np.nan
            out_yr[row] = np.nan
            continue
        for m in range(m_sets):
            v = xr[sets[0, m]]
            if sets[1, m] == 0 and sets[2, m] <= 2:
                uv = _trap_moved(sets[2, m], par_u[m, 0], par_u[m, 1], par_u[m, 2], par_u[m, 3],
                                 par_u[m, 4], par_u[m, 5], v)
            else:
                uv = mf_value(sets[1, m], sets[2, m], par_u, m, plx, ply, v)
            mu_u[m] = uv
            if not is_t1:  # lower <= upper even where rounding would put it an ulp above
                if sets[3, m] == 0 and sets[4, m] <= 2:
                    lv = _trap_moved(sets[4, m], par_l[m, 0], par_l[m, 1], par_l[m, 2],
                                     par_l[m, 3], par_l[m, 4], par_l[m, 5], v)
                else:
                    lv = mf_value(sets[3, m], sets[4, m], par_l, m, plx, ply, v)
                mu_l[m] = lv if lv < uv else uv
        for k in range(k_cons):
            fu[k] = 0.0
            fl[k] = 0.0
        for r in range(n_rules):
            f_u = 1.0
            f_l = 1.0
            for j in range(n_in):
                m = ante[r, j]
                if m < 0:
                    continue
                if and_prod:
                    f_u = f_u * mu_u[m]
                    if not is_t1:
                        f_l = f_l * mu_l[m]
                else:
                    f_u = min(f_u, mu_u[m])
                    if not is_t1:
                        f_l = min(f_l, mu_l[m])
            f_u = f_u * weight[r]
            f_l = f_l * weight[r]
            if f_u < TINY:  # subnormal firing only adds rounding noise
                f_u = 0.0
            if f_l < TINY:
                f_l = 0.0
            k = cons[r]
            if form == FORM_COS:  # per-rule centre of sets: firing adds up per consequent
                fu[k] += f_u
                if not is_t1:
                    fl[k] += f_l
            else:  # max aggregation: the max firing per consequent is all that matters
                if f_u > fu[k]:
                    fu[k] = f_u
                if not is_t1 and f_l > fl[k]:
                    fl[k] = f_l
        if is_t1:
            for k in range(k_cons):
                fl[k] = fu[k]
        if general is not None and form == FORM_COS:
            cnt = np.int64(0)
            for q in range(k_cons):
                k = cons_int[2, q]
                if fu[k] > 0.0:
                    pts[cnt] = ccent[0, k]
                    wu[cnt] = fu[k]
                    wl[cnt] = fl[k]
                    cnt += 1
            if cnt == 0:
                out_y[row] = no_fire
                out_yl[row] = no_fire
                out_yr[row] = no_fire
                continue
            if cons_t2:
                # consequent centroid intervals [c_l, c_r]: yl from the points c_l, yr from
                # the points c_r (each sorted); point methods use the midpoints
                cnt = np.int64(0)
                for q in range(k_cons):
                    k = cons_int[3, q]
                    if fu[k] > 0.0:
                        pts_r[cnt] = ccent[1, k]
                        wu_r[cnt] = fu[k]
                        wl_r[cnt] = fl[k]
                        cnt += 1
                if alg == ALG_NT or alg == ALG_BMM:
                    cnt = np.int64(0)
                    for q in range(k_cons):
                        k = cons_int[2, q]
                        if fu[k] > 0.0:
                            pts[cnt] = 0.5 * (ccent[0, k] + ccent[1, k])
                            cnt += 1
                    reduce_interval(pts, wl, wu, np.int64(0), cnt, alg, res, general)
                    out_y[row] = res[0]
                    out_yl[row] = res[1]
                    out_yr[row] = res[2]
                    continue
                if alg == ALG_EXACT:
                    yl = _exact_end(pts, wl, wu, np.int64(0), cnt, np.bool_(False))
                    yr = _exact_end(pts_r, wl_r, wu_r, np.int64(0), cnt, np.bool_(True))
                else:
                    reduce_interval(pts, wl, wu, np.int64(0), cnt, alg, res, general)
                    reduce_interval(pts_r, wl_r, wu_r, np.int64(0), cnt, alg, res_r, general)
                    yl = res[1]
                    yr = res_r[2]
                out_y[row] = 0.5 * (yl + yr)
                out_yl[row] = yl
                out_yr[row] = yr
                continue
            if is_t1:
                y = centroid(pts, wu, np.int64(0), cnt)
                out_y[row] = y
                out_yl[row] = y
                out_yr[row] = y
            else:
                reduce_interval(pts, wl, wu, np.int64(0), cnt, alg, res, general)
                out_y[row] = res[0]
                out_yl[row] = res[1]
                out_yr[row] = res[2]
            continue
        lo = n_grid
        hi = np.int64(0)
        for k in range(k_cons):
            if fu[k] > 0.0 and cons_int[1, k] > cons_int[0, k]:
                if cons_int[0, k] < lo:
                    lo = cons_int[0, k]
                if cons_int[1, k] > hi:
                    hi = cons_int[1, k]
        if lo >= hi:
            out_y[row] = no_fire
            out_yl[row] = no_fire
            out_yr[row] = no_fire
            continue
        if pieces and hi - lo > 1:
            # the sums from prefix sums over the pieces of the aggregated sets, unless lower
            # and upper are one set (then the grid path, bit for bit), the lower set is zero
            # (own lower MFs: the grid path's chains stop at once, KM steps would not) or a
            # firing is so small that the grid path's products would underflow
            use = False
            for k in range(k_cons):
                f_u = fu[k]
                if f_u > 0.0:
                    f_l = fl[k]
                    if f_u < 1e-150 or (f_l > 0.0 and f_l < 1e-150):
                        use = False
                        break
                    if own_l:  # (l differs from u even where the firings are equal)
                        if f_l > 0.0 and cons_int[8, k] > cons_int[7, k]:
                            use = True
                    elif f_l != f_u and (imp_prod or f_l < cgrid[0, k, cons_int[4, k]]):
                        use = True
            if use:
                nu = _pieces(fu, cgrid, cons_int, ccent, imp_prod, lo, hi, iwork, pwork,
                             np.int64(0))
                nl = _pieces(fl, cg_l, ci_l, sl_l, imp_prod, lo, hi, iwork, pwork, np.int64(1))
                _piece_sums(cgrid, iwork, pwork, np.int64(0), nu)
                _piece_sums(cgrid, iwork, pwork, np.int64(1), nl)
                yl = _seg_end(grid, cgrid, iwork, pwork, nu, nl, lo, hi, x0, idx, np.bool_(False))
                yr = _seg_end(grid, cgrid, iwork, pwork, nu, nl, lo, hi, x0, idx, np.bool_(True))
                out_y[row] = 0.5 * (yl + yr)
                out_yl[row] = yl
                out_yr[row] = yr
                continue
        for i in range(np.uint64(lo), np.uint64(hi)):
            agg_u[i] = 0.0
        if not is_t1 or cons_t2:  # (a type-1 system has no lower set)
            for i in range(np.uint64(lo), np.uint64(hi)):
                agg_l[i] = 0.0
        for k in range(k_cons):
            f_u = fu[k]
            if f_u <= 0.0:
                continue
            a = np.uint64(cons_int[0, k])  # unsigned indices: no wraparound, so loops vectorise
            b = np.uint64(cons_int[1, k])
            ck = cgrid_u[k]
            if imp_prod:
                for i in range(a, b):
                    v = f_u * ck[i]
                    g = agg_u[i]
                    agg_u[i] = v if v > g else g
            else:
                for i in range(a, b):
                    c = ck[i]
                    g = agg_u[i]
                    v = c if c < f_u else f_u
                    agg_u[i] = v if v > g else g
            if is_t1 and not cons_t2:
                continue
            f_l = fl[k]
            if f_l <= 0.0:
                continue
            if cons_t2:
                ck = cgrid_l[k]
            if imp_prod:
                for i in range(a, b):
                    v = f_l * ck[i]
                    g = agg_l[i]
                    agg_l[i] = v if v > g else g
            else:
                for i in range(a, b):
                    c = ck[i]
                    g = agg_l[i]
                    v = c if c < f_l else f_l
                    agg_l[i] = v if v > g else g
        # trim zero ends (products can underflow)
        while lo < hi and agg_u[lo] <= 0.0:
            lo += 1
        while hi > lo and agg_u[hi - 1] <= 0.0:
            hi -= 1
        if lo >= hi:
            out_y[row] = no_fire
            out_yl[row] = no_fire
            out_yr[row] = no_fire
            continue
        if is_t1 and not cons_t2:
            y = centroid(grid, agg_u, lo, hi)
            out_y[row] = y
            out_yl[row] = y
            out_yr[row] = y
        else:
            reduce_interval(grid, agg_l, agg_u, lo, hi, alg, res, general)
            out_y[row] = res[0]
            out_yl[row] = res[1]
            out_yr[row] = res[2]


# ---------------------------------------------------------------------------------------------
# general type-2: zSlices
@njit(cache=True, error_model="numpy")
def combine_slices(z, ys, yls, yrs, x, no_fire, out_y, out_yl, out_yr):
    """General type-2: per row, the z-weighted means of the fired slices' y, yl, yr (a slice
    that fired no rule has y = NaN); NaN yl of a fired slice (point methods) -> NaN yl, yr; no
    slice fired -> no_fire; a NaN input -> NaN."""
    k_n = ys.shape[0]
    for i in range(ys.shape[1]):
        bad = False
        for j in range(x.shape[1]):
            if np.isnan(x[i, j]):
                bad = True
        if bad:
            out_y[i] = np.nan
            out_yl[i] = np.nan
            out_yr[i] = np.nan
            continue
        num = 0.0
        numl = 0.0
        numr = 0.0
        den = 0.0
        for k in range(k_n):
            v = ys[k, i]
            if np.isnan(v):
                continue
            num += z[k] * v
            numl += z[k] * yls[k, i]
            numr += z[k] * yrs[k, i]
            den += z[k]
        if den == 0.0:
            out_y[i] = no_fire
            out_yl[i] = no_fire
            out_yr[i] = no_fire
        else:
            out_y[i] = num / den
            out_yl[i] = numl / den
            out_yr[i] = numr / den


@njit(cache=True, error_model="numpy")
def infer_slices(x, form, alg, general, universe, sets, par, pl, ante, weight, cons, grid,
                 cgrid, cons_int, ccent, flags, ys, yls, yrs):
    """General type-2 (zSlices, :mod:`floats.fuzzy.zslices`): every slice system through
    :func:`infer` in one compiled call (the per-slice arrays ``sets`` ... ``flags`` are
    stacked on a leading axis; universes, rules and the output grid are shared; no_fire is NaN,
    which marks a slice in which no rule fired). It lives in this module so that numba's cache,
    which is invalidated per source file, never keeps a copy of an older ``infer``."""
    for k in range(ys.shape[0]):
        infer(x, form, alg, np.nan, general, ys[k], yls[k], yrs[k], universe, sets[k], par[k],
              pl[k], ante, weight, cons, grid, cgrid[k], cons_int[k], ccent[k], flags[k])


def compile_pieces():
    """Compile (or load from numba's cache) the exact centroid's pieces kernels with the
    argument types :func:`infer` calls them with, on one triangle over 8 points packed as infer
    packs a system (a compiled driver would optimise them all again, ~1 s). The first run
    compiles them in the forkserver while a helper compiles :func:`compile_type_reduction`'s."""
    x = np.empty(8)
    tri = np.empty(8)
    cg = np.zeros((6, 2, 9))
    ci = np.zeros((7, 1), dtype=np.int64)
    ci[0, 0] = 1
    ci[1, 0] = 8
    ci[4, 0] = 4
    slope = np.empty((2, 1))
    slope[0, 0] = 4.0
    slope[1, 0] = 4.0
    for i in range(8):
        x[i] = i / 7.0
        tri[i] = 1.0 - abs(i - 4) / 4.0
        cg[0, 0, i] = tri[i]
        cg[2, 0, i + 1] = cg[2, 0, i] + tri[i]
        cg[4, 0, i + 1] = cg[4, 0, i] + x[i] * tri[i]
        cg[2, 1, i + 1] = i + 1.0
        cg[4, 1, i + 1] = cg[4, 1, i] + x[i]
    work = np.empty(2)
    work[0] = 0.6
    work[1] = 0.3
    pw = np.empty((10, 7))
    iw = np.empty((4, 7), dtype=np.int64)
    lo = np.int64(1)
    hi = np.int64(8)
    nu = _pieces(work[0:1], cg, ci, slope, np.bool_(False), lo, hi, iw, pw, np.int64(0))
    nl = _pieces(work[1:2], cg, ci, slope, np.bool_(False), lo, hi, iw, pw, np.int64(1))
    _piece_sums(cg, iw, pw, np.int64(0), nu)
    _piece_sums(cg, iw, pw, np.int64(1), nl)
    return _seg_end(x, cg, iw, pw, nu, nl, lo, hi, 0.0, 7.0, np.bool_(False))


# ---------------------------------------------------------------------------------------------
# compiling in parallel
def compile_type_reduction() -> None:
    """Compile (or load from numba's cache) the type-reduction kernels of the exact centroid's
    variant (``general`` None) with the argument types :func:`infer` calls them with. Compiled
    in another process (with :func:`compile_pieces`), they are in the on-disk cache when this
    process's :func:`infer` compiles, which then only loads them: the engine's first
    compilation splits over two cores (``floats.experiment._warm``)."""
    x = np.linspace(0.0, 1.0, 8)
    lower = np.zeros(8)
    upper = np.ones(8)
    work = np.empty(3)
    reduce_interval(x, lower, upper, np.int64(0), np.int64(8), np.int64(ALG_EXACT), work[0:3],
                    None)
    centroid(x, upper, np.int64(0), np.int64(8))


def type_reduction_cached() -> bool:
    """Whether numba's on-disk cache holds :func:`compile_type_reduction`'s and
    :func:`compile_pieces`'s kernels for this source (reads the cache index only)."""
    try:
        return all(bool(d._cache._cache_file._load_index())
                   for d in (reduce_interval, centroid, _pieces, _piece_sums, _seg_end))
    except Exception:  # noqa: BLE001 - numba internals: assume cached
        return True

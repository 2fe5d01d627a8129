"""The exact centroid of an IT2 system with type-1 consequents, by pieces (numba).

Contract: the aggregated upper and lower sets are a few pieces (a consequent's MF clipped or
scaled by a firing, a constant, a gap); :func:`set_pieces` lists them for one firing vector,
:func:`piece_sums` adds up their sums from the prefix sums over the grid precomputed per
consequent (``cgrid``, packed as :func:`floats.fuzzy._kernels.infer` documents), and
:func:`seg_end` finds one end (yl or yr) of the centroid interval without walking the grid:
the same switch point and bit for bit the same answer as adding up the grid points.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from floats.fuzzy import _cachekey

__all__ = ["set_pieces", "piece_sums", "seg_end"]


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
def set_pieces(f, cg, ci, slope, imp_prod, lo, hi, iw, pw, r):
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
def piece_sums(pre, iw, pw, r, n):
    """Per piece j of set r (rows of iw and pw as :func:`set_pieces`), the sums of w and of x w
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


@njit(cache=True, error_model="numpy", no_cpython_wrapper=True, inline="always")
def _switched(pre, iw, pw, nu, nl, s, ju, jl, right, sl0, sl1):
    """(piece of u, piece of l, D, N) at switch point s: points i < s on the upper set and the
    rest on the lower (yl), or i >= s on the upper (``right``, yr); the pieces are walked to
    the ones holding s from the given ones. yl's sums are taken from the left, yr's from the
    right, so each is accurate to the weights it adds. (l's prefix sums: pre[6:10] if ``pre``
    has them, as :func:`piece_sums`.)"""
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
def seg_end(x, pre, iw, pw, nu, nl, lo, hi, x0, idx, right):
    """yl (or yr, ``right``) of :func:`_exact` over the pieces (iw, pw: as :func:`set_pieces` and
    :func:`piece_sums` fill them, u's pieces set 0, l's set 1): the switch point where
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
    d = 0.0
    num = 0.0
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
    # x[s - 1] D(s) <= N(s). At s, then at its neighbour on the side where it fails. (The
    # loop above took its last sums at s, and the pieces it walked to hold s: those are the
    # sums at s, not taken again)
    step = 1 if right else -1
    q = s
    d2 = d
    n2 = num
    d = 0.0
    num = 0.0
    holds = True
    known = True
    for _ in range(2 * (hi - lo) + 4):
        if known:
            known = False
        else:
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


# numba keys the cache by this file only: fold in every kernel module's source
_cachekey.fold(globals())

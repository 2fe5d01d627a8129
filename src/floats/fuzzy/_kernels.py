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
  from prefix sums over the grid precomputed per consequent (:func:`set_pieces`, :func:`seg_end`);
  every other path adds up the grid points. Codes 3
  (two-sided Gaussian: s1, c1, s2, c2, height) and 4 (generalised bell: a, b, c, -, height)
  are the MATLAB gauss2mf / gbellmf shapes.
* type-reduction algorithm codes: 0 exact, 1 KM, 2 EKM, 3 EIASC, 4 Nie-Tan, 5 Wu-Mendel,
  6 Begian-Melek-Mendel; form codes: 0 centroid, 1 centre of sets.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from floats.fuzzy import _cachekey
from floats.fuzzy._codes import ALG_BMM, ALG_EXACT, ALG_NT, FORM_CENTROID, FORM_COS, TINY
from floats.fuzzy._membership import mf_value, trap_moved
from floats.fuzzy._piecewise import piece_sums, seg_end, set_pieces
from floats.fuzzy._reduction import centroid, exact_end, max_centroid, reduce_interval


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
                uv = trap_moved(sets[2, m], par_u[m, 0], par_u[m, 1], par_u[m, 2], par_u[m, 3],
                                 par_u[m, 4], par_u[m, 5], v)
            elif general is None:  # (never: the study variant is for trapezoid sets only)
                uv = np.nan
            else:
                uv = mf_value(sets[1, m], sets[2, m], par_u, m, plx, ply, v)
            mu_u[m] = uv
            if not is_t1:  # lower <= upper even where rounding would put it an ulp above
                if sets[3, m] == 0 and sets[4, m] <= 2:
                    lv = trap_moved(sets[4, m], par_l[m, 0], par_l[m, 1], par_l[m, 2],
                                     par_l[m, 3], par_l[m, 4], par_l[m, 5], v)
                elif general is None:
                    lv = np.nan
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
                    yl = exact_end(pts, wl, wu, np.int64(0), cnt, np.bool_(False))
                    yr = exact_end(pts_r, wl_r, wu_r, np.int64(0), cnt, np.bool_(True))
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
                nu = set_pieces(fu, cgrid, cons_int, ccent, imp_prod, lo, hi, iwork, pwork,
                             np.int64(0))
                nl = set_pieces(fl, cg_l, ci_l, sl_l, imp_prod, lo, hi, iwork, pwork, np.int64(1))
                piece_sums(cgrid, iwork, pwork, np.int64(0), nu)
                piece_sums(cgrid, iwork, pwork, np.int64(1), nl)
                yl = seg_end(grid, cgrid, iwork, pwork, nu, nl, lo, hi, x0, idx, np.bool_(False))
                yr = seg_end(grid, cgrid, iwork, pwork, nu, nl, lo, hi, x0, idx, np.bool_(True))
                out_y[row] = 0.5 * (yl + yr)
                out_yl[row] = yl
                out_yr[row] = yr
                continue
        if is_t1 and not cons_t2:  # type-1: the aggregated set's centroid, the set unmade
            y = max_centroid(grid, fu, cgrid_u, pts_r, pts, imp_prod, lo, hi)
            if np.isnan(y):  # (products underflowed to zero everywhere)
                y = no_fire
            out_y[row] = y
            out_yl[row] = y
            out_yr[row] = y
            continue
        aggregate_max(fu, cgrid_u, cons_int, imp_prod, lo, hi, agg_u)
        aggregate_max(fl, cgrid_l if cons_t2 else cgrid_u, cons_int, imp_prod, lo, hi, agg_l)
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
        reduce_interval(grid, agg_l, agg_u, lo, hi, alg, res, general)
        out_y[row] = res[0]
        out_yl[row] = res[1]
        out_yr[row] = res[2]


# ---------------------------------------------------------------------------------------------
# max aggregation on the grid
@njit(cache=True, error_model="numpy")
def aggregate_max(f, cg, cons_int, imp_prod, lo, hi, agg):
    """``agg[lo:hi]`` = the max over the consequents k with ``f[k] > 0`` of ``f[k]`` AND
    ``cg[k]`` (min, or the product with ``imp_prod``), 0 where none is above 0.

    The first two fired consequents are taken together in one pass over ``[lo, hi)`` (their
    MFs are 0 outside their supports on the grid), which also clears the range; each further
    one is maxed in over its support ``cons_int[0:2, k]``. Max and min are exact, so the values
    are those of clearing the range and maxing every consequent in over its support, but for
    the sign of a zero (0.0 AND -0.0), which no sum, product or comparison that reads the set
    can tell. Unsigned indices: no wraparound checks, so the loops vectorise."""
    k_cons = f.shape[0]
    k1 = -1
    k2 = -1
    for k in range(k_cons):
        if f[k] > 0.0:
            if k1 < 0:
                k1 = k
            elif k2 < 0:
                k2 = k
                break
    a = np.uint64(lo)
    b = np.uint64(hi)
    if k1 < 0:
        for i in range(a, b):
            agg[i] = 0.0
        return
    f1 = f[k1]
    c1 = cg[k1]
    if k2 < 0:
        if imp_prod:
            for i in range(a, b):
                agg[i] = f1 * c1[i]
        else:
            for i in range(a, b):
                c = c1[i]
                agg[i] = c if c < f1 else f1
        return
    f2 = f[k2]
    c2 = cg[k2]
    if imp_prod:
        for i in range(a, b):
            v1 = f1 * c1[i]
            v2 = f2 * c2[i]
            agg[i] = v2 if v2 > v1 else v1
    else:
        for i in range(a, b):
            c = c1[i]
            v1 = c if c < f1 else f1
            c = c2[i]
            v2 = c if c < f2 else f2
            agg[i] = v2 if v2 > v1 else v1
    for k in range(k2 + 1, k_cons):
        f_k = f[k]
        if f_k <= 0.0:
            continue
        ck = cg[k]
        if imp_prod:
            for i in range(np.uint64(cons_int[0, k]), np.uint64(cons_int[1, k])):
                v = f_k * ck[i]
                g = agg[i]
                agg[i] = v if v > g else g
        else:
            for i in range(np.uint64(cons_int[0, k]), np.uint64(cons_int[1, k])):
                c = ck[i]
                g = agg[i]
                v = c if c < f_k else f_k
                agg[i] = v if v > g else g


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


# numba keys the cache by this file only: fold in every kernel module's source
_cachekey.fold(globals())

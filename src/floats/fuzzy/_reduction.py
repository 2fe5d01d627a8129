"""Type-reduction of a sampled interval type-2 set (numba kernels, cached on disk).

Contract: :func:`centroid` is the one type-1 centroid of weights over points;
:func:`reduce_interval` writes ``[y, yl, yr]`` of the interval set (lower, upper) over
``x[lo:hi]`` with the algorithm code (exact switch-point search, KM, EKM, EIASC, Nie-Tan,
Wu-Mendel, Begian-Melek-Mendel; codes in :mod:`floats.fuzzy._codes`). The helpers compute one
quantity each (the sums at a switch point, a side's end by KM / EKM / the exact walk) and every
algorithm calls the same ones, so an IT2 set whose lower MF equals its upper MF reduces to the
type-1 centroid bit for bit.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic, overload

from floats.fuzzy import _cachekey
from floats.fuzzy._codes import ALG_BMM, ALG_EIASC, ALG_EKM, ALG_EXACT, ALG_KM, ALG_NT, TINY

__all__ = ["centroid", "exact_end", "max_centroid", "reduce_interval"]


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
    if i + np.uint64(4) <= top:  # unsigned: no wraparound checks
        stop = i + ((top - i) & ~three)
        n0, n1, n2, n3, d0, d1, d2, d3 = _lane_sums(x, w, i, stop,
                                                    (n0, n1, n2, n3, d0, d1, d2, d3))
        i = stop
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


def _lane_sums(x, w, start, stop, acc):
    """``acc`` = (n0..n3, d0..d3) with the points ``start <= i < stop`` (``start`` a multiple
    of 4, ``stop - start`` too) added in order, point i to partial i % 4: ``n += x[i] w[i]``,
    ``d += w[i]``. Compiled (see the overload below) as one 4-wide vector per block of 4
    points on C-contiguous float64 arrays: lane l of the vectors is partial l, and a vector
    add or multiply is, lane by lane, the IEEE operation the scalar code does, so the sums
    keep every bit; LLVM's loop vectoriser cannot do this itself (it would have to reorder the
    additions), numba's SLP vectoriser is off."""
    n0, n1, n2, n3, d0, d1, d2, d3 = acc
    i = start
    while i < stop:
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
    return n0, n1, n2, n3, d0, d1, d2, d3


@overload(_lane_sums)
def _lane_sums_impl(x, w, start, stop, acc):
    if (isinstance(x, types.Array) and isinstance(w, types.Array) and x.layout == "C"
            and w.layout == "C" and x.dtype == types.float64 and w.dtype == types.float64):
        return lambda x, w, start, stop, acc: _lanes4(x, w, start, stop, acc)
    return _lane_sums  # (any other array: the scalar loop above)


def _load4(builder, base, i, dbl, v4):
    """The 4 doubles at ``base[i:i + 4]`` as a vector (unaligned load)."""
    try:  # opaque pointers (llvmlite >= 0.45)
        return builder.load(builder.gep(base, [i], inbounds=True, source_etype=dbl),
                            align=8, typ=v4)
    except TypeError:  # typed pointers
        ptr = builder.bitcast(builder.gep(base, [i], inbounds=True), v4.as_pointer())
        return builder.load(ptr, align=8)


def _load1(builder, base, i, ety):
    """The element ``base[i]`` of type ``ety``."""
    try:  # opaque pointers (llvmlite >= 0.45)
        return builder.load(builder.gep(base, [i], inbounds=True, source_etype=ety), typ=ety)
    except TypeError:  # typed pointers
        return builder.load(builder.gep(base, [i], inbounds=True))


@intrinsic
def _lanes4(typingctx, x, w, start, stop, acc):
    """:func:`_lane_sums` on C-contiguous float64 arrays, as LLVM IR over <4 x double>."""
    sig = types.UniTuple(types.float64, 8)(x, w, start, stop, acc)

    def codegen(context, builder, signature, args):
        xa, wa, lo, hi, ini = args
        xary = context.make_array(signature.args[0])(context, builder, xa)
        wary = context.make_array(signature.args[1])(context, builder, wa)
        dbl = ir.DoubleType()
        v4 = ir.VectorType(dbl, 4)
        i64 = ir.IntType(64)
        nv = ir.Constant(v4, ir.Undefined)
        dv = ir.Constant(v4, ir.Undefined)
        for lane in range(4):
            at = ir.Constant(i64, lane)
            nv = builder.insert_element(nv, builder.extract_value(ini, lane), at)
            dv = builder.insert_element(dv, builder.extract_value(ini, 4 + lane), at)
        pre = builder.basic_block
        head = builder.append_basic_block("lanes4.head")
        body = builder.append_basic_block("lanes4.body")
        done = builder.append_basic_block("lanes4.done")
        builder.branch(head)
        builder.position_at_end(head)
        i = builder.phi(i64)
        n = builder.phi(v4)
        d = builder.phi(v4)
        i.add_incoming(lo, pre)
        n.add_incoming(nv, pre)
        d.add_incoming(dv, pre)
        builder.cbranch(builder.icmp_unsigned("<", i, hi), body, done)
        builder.position_at_end(body)
        xv = _load4(builder, xary.data, i, dbl, v4)
        wv = _load4(builder, wary.data, i, dbl, v4)
        n_next = builder.fadd(n, builder.fmul(xv, wv))
        d_next = builder.fadd(d, wv)
        i_next = builder.add(i, ir.Constant(i64, 4))
        i.add_incoming(i_next, body)
        n.add_incoming(n_next, body)
        d.add_incoming(d_next, body)
        builder.branch(head)
        builder.position_at_end(done)
        out = [builder.extract_element(n, ir.Constant(i64, lane)) for lane in range(4)]
        out += [builder.extract_element(d, ir.Constant(i64, lane)) for lane in range(4)]
        return context.make_tuple(builder, signature.return_type, out)

    return sig, codegen


@njit(cache=True, error_model="numpy")
def max_centroid(x, f, cg, ks, fs, imp_prod, lo, hi):
    """``centroid(x, agg, lo, hi)`` of the max aggregation ``agg[i]`` = max over the
    consequents k with ``f[k] > 0`` of ``f[k]`` AND ``cg[k, i]`` (min, or the product with
    ``imp_prod``), without making ``agg``: each point's weight is made where it is added, in
    the centroid's order (point i into partial i % 4), so the result has every bit of
    ``aggregate_max`` then :func:`centroid` (max and min are exact; a weight of either zero
    adds nothing). NaN when every weight is zero (no rule fired on the range). ``ks``, ``fs``:
    float64 scratch of at least K entries (``ks`` holds the fired consequents' indices, as
    floats: exact, and no integer scratch to make per call); ``cg``'s rows must be 0 outside the
    consequents' supports (as on the grid). The arrays must be C-contiguous, as :func:`infer`
    passes them (no scalar version to compile as well). The blocks of four points are one
    4-wide vector each (:func:`_max_lanes4`), so the aggregation's work hides under the
    latency of the sums' additions."""
    nk = 0
    for k in range(f.shape[0]):
        if f[k] > 0.0:
            ks[nk] = np.float64(k)
            fs[nk] = f[k]
            nk += 1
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
        w = _max_at(cg, ks, fs, nk, imp_prod, i)
        if r == 1:
            n1 += x[i] * w
            d1 += w
        elif r == 2:
            n2 += x[i] * w
            d2 += w
        else:
            n3 += x[i] * w
            d3 += w
        i += np.uint64(1)
    if i + np.uint64(4) <= top:
        stop = i + ((top - i) & ~three)
        n0, n1, n2, n3, d0, d1, d2, d3 = _max_lanes4(x, cg, ks, fs, np.int64(nk), imp_prod, i,
                                                     stop, (n0, n1, n2, n3, d0, d1, d2, d3))
        i = stop
    while i < top:
        r = i & three
        w = _max_at(cg, ks, fs, nk, imp_prod, i)
        if r == 0:
            n0 += x[i] * w
            d0 += w
        elif r == 1:
            n1 += x[i] * w
            d1 += w
        else:
            n2 += x[i] * w
            d2 += w
        i += np.uint64(1)
    den = (d0 + d1) + (d2 + d3)
    if den == 0.0:
        return np.nan
    return ((n0 + n1) + (n2 + n3)) / den


@njit(cache=True, error_model="numpy")
def _max_at(cg, ks, fs, nk, imp_prod, i):
    """The aggregated weight at point i (:func:`max_centroid`)."""
    g = 0.0
    for j in range(nk):
        c = cg[np.int64(ks[j]), i]
        f = fs[j]
        if imp_prod:
            v = f * c
        else:
            v = c if c < f else f
        g = v if v > g else g
    return g


_FIXED = 4  # fired consequents up to this many: a loop with their rows and firings hoisted


@intrinsic
def _max_lanes4(typingctx, x, cg, ks, fs, nk, imp_prod, start, stop, acc):
    """:func:`max_centroid`'s blocks of four points ``start <= i < stop`` (both multiples of
    4) added to ``acc`` = (n0..n3, d0..d3), point i into partial i % 4 (as
    :func:`_lane_sums`), as LLVM IR over <4 x double>: per block, the weights
    w = max_j (fs[j] AND cg[ks[j], i:i + 4]), then n += x w and d += w, lane by lane the
    scalar code's IEEE operations (the max starts from the first consequent's
    values rather than +0: they differ at most in the sign of a zero, which adds nothing).
    With min implication one loop per count of fired consequents up to ``_FIXED`` (their
    rows' offsets and firings loaded once, before the loop), a loop over them otherwise (and
    with product implication: fewer loops, less to compile)."""
    arrays = (x, cg, ks, fs)
    if not (all(isinstance(a, types.Array) and a.layout == "C" and a.dtype == types.float64
                for a in arrays) and cg.ndim == 2):
        return None  # (C-contiguous float64 arrays only)
    sig = types.UniTuple(types.float64, 8)(x, cg, ks, fs, nk, imp_prod, start, stop, acc)

    def codegen(context, builder, signature, args):
        xa, ca, ka, fa, nkv, impv, lo, hi, ini = args
        xary = context.make_array(signature.args[0])(context, builder, xa)
        cary = context.make_array(signature.args[1])(context, builder, ca)
        kary = context.make_array(signature.args[2])(context, builder, ka)
        fary = context.make_array(signature.args[3])(context, builder, fa)
        dbl = ir.DoubleType()
        v4 = ir.VectorType(dbl, 4)
        i64 = ir.IntType(64)
        ncol = builder.extract_value(cary.shape, 1)
        imp = builder.icmp_unsigned("!=", impv, ir.Constant(impv.type, 0))
        nv = ir.Constant(v4, ir.Undefined)
        dv = ir.Constant(v4, ir.Undefined)
        for lane in range(4):
            at = ir.Constant(i64, lane)
            nv = builder.insert_element(nv, builder.extract_value(ini, lane), at)
            dv = builder.insert_element(dv, builder.extract_value(ini, 4 + lane), at)

        def splat(f):
            fv = ir.Constant(v4, ir.Undefined)
            for lane in range(4):
                fv = builder.insert_element(fv, f, ir.Constant(i64, lane))
            return fv

        def fired(j):  # (row offset, firing as a vector) of the j-th fired consequent
            k = builder.fptosi(_load1(builder, kary.data, j, dbl), i64)
            return builder.mul(k, ncol), splat(_load1(builder, fary.data, j, dbl))

        def weight(prod, row, fv, i):
            cv = _load4(builder, cary.data, builder.add(row, i), dbl, v4)
            if prod:
                return builder.fmul(fv, cv)
            return builder.select(builder.fcmp_ordered("<", cv, fv), cv, fv)

        def highest(v, g):
            return v if g is None else builder.select(builder.fcmp_ordered(">", v, g), v, g)

        def loop(tag, prod, weights):
            """A loop over the blocks from the current block; ``weights(i)`` emits a block's
            weights. Returns (its exit block, n, d)."""
            pre = builder.basic_block
            head = builder.append_basic_block(f"maxlanes.{tag}.head")
            body = builder.append_basic_block(f"maxlanes.{tag}.body")
            out = builder.append_basic_block(f"maxlanes.{tag}.out")
            builder.branch(head)
            builder.position_at_end(head)
            i = builder.phi(i64)
            n = builder.phi(v4)
            d = builder.phi(v4)
            i.add_incoming(lo, pre)
            n.add_incoming(nv, pre)
            d.add_incoming(dv, pre)
            builder.cbranch(builder.icmp_unsigned("<", i, hi), body, out)
            builder.position_at_end(body)
            xv = _load4(builder, xary.data, i, dbl, v4)
            g = weights(i)
            tail = builder.basic_block
            i.add_incoming(builder.add(i, ir.Constant(i64, 4)), tail)
            n.add_incoming(builder.fadd(n, builder.fmul(xv, g)), tail)
            d.add_incoming(builder.fadd(d, g), tail)
            builder.branch(head)
            builder.position_at_end(out)
            return out, n, d

        def general(prod):
            def weights(i):  # a loop over the fired consequents
                pre = builder.basic_block
                khead = builder.append_basic_block("maxlanes.khead")
                kbody = builder.append_basic_block("maxlanes.kbody")
                kdone = builder.append_basic_block("maxlanes.kdone")
                builder.branch(khead)
                builder.position_at_end(khead)
                j = builder.phi(i64)
                g = builder.phi(v4)
                j.add_incoming(ir.Constant(i64, 0), pre)
                g.add_incoming(ir.Constant(v4, [0.0] * 4), pre)
                builder.cbranch(builder.icmp_signed("<", j, nkv), kbody, kdone)
                builder.position_at_end(kbody)
                row, fv = fired(j)
                g_next = highest(weight(prod, row, fv, i), g)
                j.add_incoming(builder.add(j, ir.Constant(i64, 1)), kbody)
                g.add_incoming(g_next, kbody)
                builder.branch(khead)
                builder.position_at_end(kdone)
                return g
            return weights

        def fixed(prod, m):
            rows = [fired(ir.Constant(i64, j)) for j in range(m)]

            def weights(i):
                g = None
                for row, fv in rows:
                    g = highest(weight(prod, row, fv, i), g)
                return g
            return weights

        done = builder.append_basic_block("maxlanes.done")
        exits = []
        by_imp = {}
        for prod in (False, True):
            by_imp[prod] = builder.append_basic_block(f"maxlanes.imp{int(prod)}")
        builder.cbranch(imp, by_imp[True], by_imp[False])
        for prod in (False, True):
            builder.position_at_end(by_imp[prod])
            if not prod:  # min implication (the study's): fixed counts first
                other = builder.append_basic_block("maxlanes.imp0.any")
                cases = [builder.append_basic_block(f"maxlanes.imp0.k{m}")
                         for m in range(1, _FIXED + 1)]
                sw = builder.switch(nkv, other)
                for m, blk in enumerate(cases, start=1):
                    sw.add_case(ir.Constant(nkv.type, m), blk)
                for m, blk in enumerate(cases, start=1):
                    builder.position_at_end(blk)
                    exits.append(loop(f"imp0.k{m}", prod, fixed(prod, m)))
                    builder.branch(done)
                builder.position_at_end(other)
            exits.append(loop(f"imp{int(prod)}.any", prod, general(prod)))
            builder.branch(done)
        builder.position_at_end(done)
        n = builder.phi(v4)
        d = builder.phi(v4)
        for blk, n_out, d_out in exits:
            n.add_incoming(n_out, blk)
            d.add_incoming(d_out, blk)
        out = [builder.extract_element(n, ir.Constant(i64, lane)) for lane in range(4)]
        out += [builder.extract_element(d, ir.Constant(i64, lane)) for lane in range(4)]
        return context.make_tuple(builder, signature.return_type, out)

    return sig, codegen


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
    weights, for :func:`exact_end`."""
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
def exact_end(x, l, u, lo, hi, right):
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


# numba keys the cache by this file only: fold in every kernel module's source
_cachekey.fold(globals())

"""The compiled form of a :class:`~floats.fuzzy.system.FuzzySystem`: flat arrays for the kernels,
built once per system object (cached on it), plus the thin per-call wrapper."""

from __future__ import annotations

import numba
import numpy as np

from floats.errors import FloatsError
from floats.fuzzy import _codes, _kernels, _membership, _reduction
from floats.fuzzy.sets import _mf_values, encode_term
from floats.fuzzy.system import ALGORITHMS, FORMS, Inference, parse_type_reduction


class CompiledSystem:
    """Arrays describing one system; ``evaluate`` calls the kernel."""

    def __init__(self, system):
        self.system = system
        self.n_inputs = len(system.inputs)
        self.is_t1 = not any(v.is_type2 for v in system.inputs)  # lower firing == upper
        points: list = []
        set_var, cu, mu, pu, cl, ml, pl = [], [], [], [], [], [], []
        index = {}
        for j, var in enumerate(system.inputs):
            for t in var.terms:
                (a, b, c), (d, e, f) = encode_term(t.mf, points)
                index[(var.name, t.label)] = len(set_var)
                set_var.append(j)
                cu.append(a)
                mu.append(b)
                pu.append(c)
                cl.append(d)
                ml.append(e)
                pl.append(f)
        self.ulo = np.array([v.universe[0] for v in system.inputs])
        self.uhi = np.array([v.universe[1] for v in system.inputs])
        self.set_var = np.array(set_var, dtype=np.int64)
        self.code_u = np.array(cu, dtype=np.int64)
        self.mod_u = np.array(mu, dtype=np.int64)
        self.par_u = np.array(pu, dtype=np.float64)
        self.code_l = np.array(cl, dtype=np.int64)
        self.mod_l = np.array(ml, dtype=np.int64)
        self.par_l = np.array(pl, dtype=np.float64)
        self.plx = np.array([p[0] for p in points] or [0.0])
        self.ply = np.array([p[1] for p in points] or [0.0])
        names = system.input_names
        out_labels = system.output.labels
        self.ante = np.full((len(system.rules), self.n_inputs), -1, dtype=np.int64)
        self.weight = np.empty(len(system.rules))
        self.cons = np.empty(len(system.rules), dtype=np.int64)
        for r, rule in enumerate(system.rules):
            for name, label in rule.antecedent:
                self.ante[r, names.index(name)] = index[(name, label)]
            self.weight[r] = rule.weight
            self.cons[r] = out_labels.index(rule.consequent)
        lo, hi = system.output.universe
        self.grid = np.linspace(lo, hi, system.n_points)
        k = len(out_labels)
        self.cons_t2 = system.output.is_type2
        self._t1_centroid = self.is_t1 and not self.cons_t2  # (any alg: the T1 centroid)
        # every input set a trapezoid (triangle, shoulder), plain or moved: the only sets the
        # study variant (general None) compiles; any other set takes the general variant
        self._traps = bool(np.all(_codes.is_trapezoid(self.code_u, self.mod_u)) and (
            self.is_t1 or np.all(_codes.is_trapezoid(self.code_l, self.mod_l))))
        self.cgrid = np.empty((k, system.n_points))
        self.cgrid_l = np.empty((k, system.n_points)) if self.cons_t2 else np.empty((0, 0))
        self.slo = np.zeros(k, dtype=np.int64)
        self.shi = np.zeros(k, dtype=np.int64)
        self._fine = (lo, hi, system.set_centroid_points)
        self._cons_enc = []
        for i, t in enumerate(system.output.terms):
            (code, mod, par), (code_l, mod_l, par_l) = encode_term(t.mf, plist := [])
            px = np.array([p[0] for p in plist] or [0.0])
            py = np.array([p[1] for p in plist] or [0.0])
            par = np.array(par)
            # (triangles and trapezoids by numpy, with the kernel's arithmetic: the same bits,
            # and no membership kernel for a first run to compile)
            vals = _mf_values(code, mod, par, px, py, self.grid)
            self.cgrid[i] = vals
            nz = np.nonzero(vals > 0.0)[0]
            if nz.size:
                self.slo[i] = nz[0]
                self.shi[i] = nz[-1] + 1
            elif not np.any(_mf_values(code, mod, par, px, py, self._fine_grid()) > 0.0):
                # (the output grid's points are points of the fine grid: only a set that is zero
                # on the output grid needs the fine one to be told apart)
                raise FloatsError(
                    f"output.sets.{t.label}: the set is zero over the whole output universe"
                )
            par_l = np.array(par_l)
            self._cons_enc.append((code, mod, par, px, py, code_l, mod_l, par_l))
            if self.cons_t2:  # the lower MF (capped by the upper, as for inputs) on the grid
                self.cgrid_l[i] = np.minimum(
                    _mf_values(code_l, mod_l, par_l, px, py, self.grid), vals)
        # the consequents' centroids (on a fine grid of set_centroid_points) are needed by
        # centre of sets only: computed on its first use (they cost more than the rest)
        self._centres = None
        self.and_prod = system.and_op == "prod"
        self.imp_prod = system.implication == "prod"
        self.no_fire = float(system.no_fire_value)
        self._tr_cache: dict = {}
        self._arrays: dict = {}
        self._calls: dict = {}  # type_reduction -> see _call
        self._piece_arrays = None
        self.default_tr = self.parse(None)

    def _fine_grid(self):
        lo, hi, n = self._fine
        return np.linspace(lo, hi, n)

    def centres(self):
        """``(ccent, corder, ccent_r, corder_r)``: each consequent's centroid (the ends of its
        centroid interval for IT2 consequents, exact type-reduction) on the fine grid, and
        the consequents in the order of each."""
        if self._centres is None:
            fine = self._fine_grid()
            k = len(self._cons_enc)
            ccent = np.empty(k)
            ccent_r = np.empty(k) if self.cons_t2 else np.empty(0)
            res = np.empty(3)
            for i, (code, mod, par, px, py, code_l, mod_l, par_l) in enumerate(self._cons_enc):
                fv = _membership.mf_values(code, mod, par, px, py, fine)
                if not self.cons_t2:
                    ccent[i] = _reduction.centroid(fine, fv, 0, fine.shape[0])
                    continue
                fl = np.minimum(_membership.mf_values(code_l, mod_l, par_l, px, py, fine), fv)
                nzf = np.nonzero(fv > 0.0)[0]
                _reduction.reduce_interval(fine, fl, fv, int(nzf[0]), int(nzf[-1]) + 1,
                                         _codes.ALG_EXACT, res, None)
                ccent[i] = res[1]
                ccent_r[i] = res[2]
            corder = np.argsort(ccent, kind="stable").astype(np.int64)
            corder_r = (np.argsort(ccent_r, kind="stable").astype(np.int64)
                        if self.cons_t2 else np.empty(0, dtype=np.int64))
            self._centres = (ccent, corder, ccent_r, corder_r)
        return self._centres

    @property
    def ccent(self):
        return self.centres()[0]

    @property
    def corder(self):
        return self.centres()[1]

    @property
    def ccent_r(self):
        return self.centres()[2]

    @property
    def corder_r(self):
        return self.centres()[3]

    def parse(self, type_reduction):
        hit = self._tr_cache.get(type_reduction)
        if hit is None:
            s = self.system
            form, alg = parse_type_reduction(type_reduction, s.defuzzification, s.type_reduction)
            hit = (FORMS[form], ALGORITHMS[alg])
            self._tr_cache[type_reduction] = hit
        return hit

    def evaluate(self, x, type_reduction=None) -> Inference:
        call = self._calls.get(type_reduction)
        if call is None:
            call = self._call(type_reduction)
        fn, form, alg, general, arrays = call
        if (type(x) is _NDARRAY and x.dtype is _F64 and x.ndim == 1
                and x.shape[0] == self.n_inputs and x.flags.carray):
            # one row, already the kernel's kind of array: input_rows' answer, made cheaper
            x = x[None]
            n = 1
        else:
            x = input_rows(x, self.system, self.n_inputs)
            n = x.shape[0]
        y = _empty(n)
        yl = _empty(n)
        yr = _empty(n)
        fn(x, form, alg, self.no_fire, general, y, yl, yr, *arrays)
        if fn is _INFER:
            self._resolve(type_reduction, x, y)
        return _tuple_new(Inference, (y, yl, yr))  # (Inference(y, yl, yr) without its __new__)

    def _call(self, type_reduction):
        """``(kernel, form, alg, general, arrays)`` for a type-reduction (cached per
        ``type_reduction`` argument): the kernel is numba's dispatcher until its first call,
        then (:meth:`_resolve`) the compiled function itself."""
        form, alg = self.default_tr if type_reduction is None else self.parse(type_reduction)
        arrays = self._arrays.get(form)
        if arrays is None:
            arrays = self._arrays[form] = self._system_arrays(form)
        # general None: the kernel compiled for the centroid form's exact type-reduction alone
        # and trapezoid input sets (so that a first run compiles only that), which every
        # type-1 system's centroid takes too
        general = (None if form == _CENTROID and (alg == _EXACT or self._t1_centroid)
                   and self._traps else _GENERAL)
        call = self._calls[type_reduction] = (_kernels.infer, form, alg, general, arrays)
        return call

    def _resolve(self, type_reduction, x, y):
        """After a first call: keep the compiled overload of the kernel for these argument
        types, called without numba's dispatcher (which types every argument of every call,
        ~0.6 us of a one-row call). Safe because :func:`input_rows` hands the kernel only
        aligned, writeable, C-contiguous float64 rows and the outputs are fresh arrays, so
        every later call has these types too."""
        fn, form, alg, general, arrays = self._calls[type_reduction]
        args = (x, form, alg, self.no_fire, general, y, y, y, *arrays)
        try:
            sig = tuple(numba.typeof(a) for a in args)
            entry = _kernels.infer.overloads[sig].entry_point
        except (KeyError, AttributeError, TypeError, ValueError):
            return  # (keep the dispatcher)
        self._calls[type_reduction] = (entry, form, alg, general, arrays)

    def run(self, x, form, alg, no_fire, y, yl, yr):
        """The kernel call: rows ``x`` (C-contiguous, checked) into the given output arrays,
        ``no_fire`` the answer for rows where no rule fires (general type-2 passes NaN)."""
        arrays = self._arrays.get(form)
        if arrays is None:
            arrays = self._arrays[form] = self._system_arrays(form)
        # general None: the kernel compiled for the centroid form's exact type-reduction alone
        # (so that a first run compiles only that), which every type-1 system's centroid takes
        # too; written out here, because a method call costs a one-row call ~80 ns
        general = (None if form == _CENTROID and (alg == _EXACT or self._t1_centroid)
                   and self._traps else _GENERAL)
        _kernels.infer(x, form, alg, no_fire, general, y, yl, yr, *arrays)

    def _pieces(self):
        """``(flag, upper, lower)`` for the exact centroid's sums over pieces of the aggregated
        sets (:func:`floats.fuzzy._piecewise.set_pieces`). ``flag``: 0 when the consequents lack
        the structure that needs (the grid path), 1 when both sets are pieces of the upper MFs
        (type-1 consequents, or IT2 ones whose lower MFs are their upper ones on the grid), 2
        for IT2 consequents whose upper and lower MFs each have it (the lower set from the
        lower MFs). ``upper``: ``(peak, sorder, cross, slope, cpre)`` of the upper MFs (see
        :func:`_structure`), ``lower``: ``(slo, shi, peak, sorder, cross, slope, cpre)`` of
        the lower MFs (flag 2; else the upper MFs')."""
        cg = self.cgrid
        k = cg.shape[0]
        own = self.cons_t2 and not np.array_equal(self.cgrid_l, cg)
        ok, *upper = _structure(cg, self.slo, self.shi, self.grid, own)
        ok = ok and (own or not self.is_t1) and k > 0  # (type-1 inputs: u == l unless own)
        lower = (self.slo, self.shi, *upper)
        if own and ok:
            cl = self.cgrid_l
            slo = np.zeros(k, dtype=np.int64)
            shi = np.zeros(k, dtype=np.int64)
            for i in range(k):
                nz = np.nonzero(cl[i] > 0.0)[0]
                if nz.size:
                    slo[i] = nz[0]
                    shi[i] = nz[-1] + 1
            ok_l, *rest = _structure(cl, slo, shi, self.grid, True)
            if ok_l:
                lower = (slo, shi, *rest)
            ok = ok_l
        return (2 if own else 1) if ok else 0, upper, lower

    def _system_arrays(self, form, pieces=True):
        """The kernel's arguments that describe the system, packed in its order (built once
        per form: looking up and passing thirty arrays on every call costs more than a row's
        inference). ``pieces=False``: the exact centroid sums the grid points
        (the path the other type-reductions take; the tests compare the two). With IT2
        consequents cgrid, cons_int and (centroid form) ccent have the lower MFs' rows too."""
        if self._piece_arrays is None:
            self._piece_arrays = self._pieces()
        flag, (peak, sorder, cross, slope, cpre), lower = self._piece_arrays
        if not (pieces and form == _codes.FORM_CENTROID):
            flag = 0
        if form == _codes.FORM_COS:
            ccent, corder, ccent_r, corder_r = self.centres()
            if not self.cons_t2:  # type-1 consequents: the right ends are the left ends
                ccent_r, corder_r = ccent, corder
            cent = [ccent, ccent_r]
        else:  # the centroid form reads no centres: ccent holds the pieces' slopes instead
            corder = corder_r = np.arange(self.cgrid.shape[0], dtype=np.int64)
            cent = [*slope]
        ints = [self.slo, self.shi, corder, corder_r, peak, sorder, cross]
        if self.cons_t2:
            slo_l, shi_l, peak_l, sorder_l, cross_l, slope_l, cpre_l = lower
            ints += [slo_l, shi_l, corder, corder_r, peak_l, sorder_l, cross_l]
            cpre = np.concatenate([cpre, cpre_l])
            if form == _codes.FORM_CENTROID:
                cent += [*slope_l]
        return (
            np.stack([self.ulo, self.uhi]),
            np.stack([self.set_var, self.code_u, self.mod_u, self.code_l, self.mod_l]),
            np.stack([self.par_u, self.par_l]),
            np.stack([self.plx, self.ply]),
            self.ante, self.weight, self.cons, self.grid,
            self._packed_grid(cpre),
            np.stack(ints),
            np.stack(cent),
            np.array([self.is_t1, self.and_prod, self.imp_prod, self.cons_t2, flag],
                     dtype=np.int64),
        )

    def _packed_grid(self, cpre):
        """The kernel's ``cgrid``: upper and lower consequent MFs on the grid (padded by a
        row and a column) and the prefix sums ``cpre`` (4 rows; 8 with IT2 consequents, the
        lower MFs' after the upper ones')."""
        k, n = self.cgrid.shape
        out = np.zeros((2 + cpre.shape[0], k + 1, n + 1))
        out[0, :k, :n] = self.cgrid
        out[1, :k, :n] = self.cgrid_l if self.cons_t2 else self.cgrid
        out[2:] = cpre
        return out


def _structure(cg, slo, shi, x, general):
    """``(ok, peak, sorder, cross, slope, cpre)`` of the MFs ``cg`` (K, N) on the grid ``x``
    with supports [slo, shi): ``ok`` when they have the structure the pieces need, each
    unimodal on the grid (first maximum ``peak``) and, sorted by support (``sorder``), where
    two overlap the earlier one does not rise and the later one does not fall. ``general``
    False: only neighbours may overlap and every set must be nonzero somewhere on the grid (the
    check type-1 consequents have always had); True: any number may overlap (the later one then
    ending no earlier), sets zero on the whole grid are skipped. ``cross[q]``: where the set
    sorder[q + 1] rises above sorder[q]; ``slope``: points per unit of membership on each
    rising edge (0: from the start to the first maximum) and falling edge (1: from the last
    maximum to the end); ``cpre`` the prefix sums of each MF and of x times it,
    each correctly rounded (summed exactly in integers) and kept as hi + lo, plus a row of 1."""
    k, n = cg.shape
    peak = np.argmax(cg, axis=1).astype(np.int64)
    cpre = np.zeros((4, k + 1, n + 1))
    cross = np.zeros(k, dtype=np.int64)
    slope = np.zeros((2, k))
    if general:
        sorder = np.lexsort((shi, slo)).astype(np.int64)
    else:
        sorder = np.argsort(slo, kind="stable").astype(np.int64)
    ok = True
    for i in range(k):
        a, b, p = slo[i], shi[i], peak[i]
        c = cg[i]
        ok = ok and (b > a or general) and bool(np.all(np.diff(c[a:p + 1]) >= 0.0)) and bool(
            np.all(np.diff(c[p:b]) <= 0.0))
    if general:
        live = [i for i in sorder if shi[i] > slo[i]]
        for q, i in enumerate(live):
            for j in live[q + 1:]:
                a, b = slo[j], shi[i]
                if a < b:  # the overlap [a, b): i does not rise, j does not fall
                    ok = ok and shi[j] >= b and bool(np.all(np.diff(cg[i, a:b]) <= 0.0)) and (
                        bool(np.all(np.diff(cg[j, a:b]) >= 0.0)))
    else:
        for q in range(k - 1):
            i, j = sorder[q], sorder[q + 1]
            ok = ok and slo[j] > slo[i] and shi[j] > shi[i]
            if q + 2 < k:
                ok = ok and shi[i] <= slo[sorder[q + 2]]
            if slo[j] < shi[i]:  # the overlap [slo_j, shi_i)
                ok = ok and slo[j] >= peak[i] and shi[i] - 1 <= peak[j]
    if not ok:
        return False, peak, sorder, cross, slope, cpre
    for q in range(k - 1):
        i, j = sorder[q], sorder[q + 1]
        a, b = slo[j], shi[i]
        above = np.nonzero(cg[j, a:b] > cg[i, a:b])[0] if a < b else np.zeros(0)
        cross[q] = a + int(above[0]) if above.size else b
    for i in range(k):
        a, b, p = slo[i], shi[i], peak[i]
        if b <= a:
            continue
        last = b - 1 - int(np.argmax(cg[i, a:b][::-1]))  # the last maximum
        if cg[i, p] - cg[i, a] > 1e-9:
            slope[0, i] = (p - a) / (cg[i, p] - cg[i, a])
        if cg[i, p] - cg[i, b - 1] > 1e-9:
            slope[1, i] = (b - 1 - last) / (cg[i, p] - cg[i, b - 1])
    for i in range(k):
        cpre[0:2, i] = _exact_prefix(cg[i])
        cpre[2:4, i] = _exact_prefix(x * cg[i])
    cpre[0, k] = np.arange(n + 1, dtype=np.float64)
    cpre[2:4, k] = _exact_prefix(x)
    return True, peak, sorder, cross, slope, cpre


def _exact_prefix(v) -> np.ndarray:
    """(hi, lo) with hi[i] + lo[i] = sum of v[:i] to twice float64's precision: the floats are
    summed exactly as integers (scaled by a common power of two), hi[i] is that sum correctly
    rounded and lo[i] the rest, rounded. The difference of two prefix sums taken as
    (hi[b] - hi[a]) + (lo[b] - lo[a]) is then accurate to the size of the range's sum."""
    m, e = np.frexp(np.asarray(v, dtype=np.float64))
    mant = (m * 2.0**53).astype(np.int64)  # exact: |m| < 1 has 53 bits
    e = e.astype(np.int64) - 53
    base = min(int(e.min()) if e.size else 0, 0)
    scale = 1 << -base
    out = np.zeros((2, len(mant) + 1))
    total = 0
    for i, (mi, ei) in enumerate(zip(mant.tolist(), (e - base).tolist())):
        total += mi << ei
        h = total / scale
        num, den = h.as_integer_ratio()
        out[0, i + 1] = h
        out[1, i + 1] = (total - num * (scale // den)) / scale
    return out


_GENERAL, _CENTROID, _EXACT = _codes.GENERAL, _codes.FORM_CENTROID, _codes.ALG_EXACT


def input_rows(x, system, n_inputs: int | None = None) -> np.ndarray:
    """Inputs as an aligned, writeable, C-contiguous float64 array (n, n_inputs) (one row for a
    1-D ``x``; a copy when ``x`` is not such an array), or a one-line error naming the expected
    columns. (Cheap on purpose: it runs on every call; an array of the right kind passes
    through the first test alone.)"""
    if type(x) is not np.ndarray or x.dtype is not _F64:
        x = np.asarray(x, dtype=np.float64)
    if x.ndim == 1:
        x = x.reshape(1, x.shape[0])
    if n_inputs is None:
        n_inputs = len(system.inputs)
    if x.ndim != 2 or x.shape[1] != n_inputs:
        raise FloatsError(
            f"x: expected shape (n, {n_inputs}) with columns "
            f"{', '.join(system.input_names)}, got {x.shape}"
        )
    if not x.flags.carray:  # (C-contiguous, aligned and writeable)
        x = np.array(x, order="C")
    return x


_F64 = np.dtype(np.float64)
_NDARRAY = np.ndarray
_INFER = _kernels.infer
_empty = np.empty
_tuple_new = tuple.__new__


def compile_system(system) -> CompiledSystem:
    return CompiledSystem(system)

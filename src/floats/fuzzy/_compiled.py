"""The compiled form of a :class:`~floats.fuzzy.system.FuzzySystem`: flat arrays for the kernels,
built once per system object (cached on it), plus the thin per-call wrapper."""

from __future__ import annotations

import numpy as np

from floats.errors import FloatsError
from floats.fuzzy import _kernels
from floats.fuzzy.sets import encode_term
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
            vals = _kernels.mf_values(code, mod, par, px, py, self.grid)
            self.cgrid[i] = vals
            nz = np.nonzero(vals > 0.0)[0]
            if nz.size:
                self.slo[i] = nz[0]
                self.shi[i] = nz[-1] + 1
            elif not np.any(_kernels.mf_values(code, mod, par, px, py, self._fine_grid()) > 0.0):
                # (the output grid's points are points of the fine grid: only a set that is zero
                # on the output grid needs the fine one to be told apart)
                raise FloatsError(
                    f"output.sets.{t.label}: the set is zero over the whole output universe"
                )
            par_l = np.array(par_l)
            self._cons_enc.append((code, mod, par, px, py, code_l, mod_l, par_l))
            if self.cons_t2:  # the lower MF (capped by the upper, as for inputs) on the grid
                self.cgrid_l[i] = np.minimum(
                    _kernels.mf_values(code_l, mod_l, par_l, px, py, self.grid), vals)
        # the consequents' centroids (on a fine grid of set_centroid_points) are needed by
        # centre of sets only: computed on its first use (they cost more than the rest)
        self._centres = None
        self.and_prod = system.and_op == "prod"
        self.imp_prod = system.implication == "prod"
        self.no_fire = float(system.no_fire_value)
        self._tr_cache: dict = {}
        self._arrays: dict = {}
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
                fv = _kernels.mf_values(code, mod, par, px, py, fine)
                if not self.cons_t2:
                    ccent[i] = _kernels.centroid(fine, fv, 0, fine.shape[0])
                    continue
                fl = np.minimum(_kernels.mf_values(code_l, mod_l, par_l, px, py, fine), fv)
                nzf = np.nonzero(fv > 0.0)[0]
                _kernels.reduce_interval(fine, fl, fv, int(nzf[0]), int(nzf[-1]) + 1,
                                         _kernels.ALG_EXACT, res, None)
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
        form, alg = self.default_tr if type_reduction is None else self.parse(type_reduction)
        x = input_rows(x, self.system, self.n_inputs)
        n = x.shape[0]
        y = np.empty(n)
        yl = np.empty(n)
        yr = np.empty(n)
        self.run(x, form, alg, self.no_fire, y, yl, yr)
        return Inference(y, yl, yr)

    def run(self, x, form, alg, no_fire, y, yl, yr):
        """The kernel call: rows ``x`` (C-contiguous, checked) into the given output arrays,
        ``no_fire`` the answer for rows where no rule fires (general type-2 passes NaN)."""
        arrays = self._arrays.get(form)
        if arrays is None:
            arrays = self._arrays[form] = self._system_arrays(form)
        _kernels.infer(x, form, alg, no_fire, self.general(form, alg), y, yl, yr, *arrays)

    def general(self, form, alg):
        """The kernel's ``general`` argument: None (the kernel compiled for the centroid form's
        exact type-reduction alone, so that a first run compiles only that) for that and for
        any type-1 system's centroid, else ``_kernels.GENERAL``."""
        if form == _kernels.FORM_CENTROID and (alg == _kernels.ALG_EXACT or self._t1_centroid):
            return None
        return _kernels.GENERAL

    def _pieces(self):
        """``(ok, peak, sorder, cross, slope, cpre)`` for the exact centroid's sums over pieces
        of the aggregated sets (:func:`floats.fuzzy._kernels._pieces`): ``ok`` when the type-1
        consequents have the structure that needs (each unimodal on the grid, no support inside
        another, only neighbours overlapping, and on an overlap the left set does not rise and
        the right one does not fall); ``cpre`` holds the prefix sums, each correctly rounded
        (summed exactly in integers)."""
        cg = self.cgrid
        k, n = cg.shape
        peak = np.argmax(cg, axis=1).astype(np.int64)
        sorder = np.argsort(self.slo, kind="stable").astype(np.int64)
        cpre = np.zeros((4, k + 1, n + 1))
        # (IT2 consequents whose lower MFs are their upper ones on the grid are type-1 ones)
        ok = (not self.cons_t2 or np.array_equal(self.cgrid_l, cg)) and not self.is_t1 and k > 0
        for i in range(k):
            a, b, p = self.slo[i], self.shi[i], peak[i]
            c = cg[i]
            ok = ok and b > a and bool(np.all(np.diff(c[a:p + 1]) >= 0.0)) and bool(
                np.all(np.diff(c[p:b]) <= 0.0))
        for q in range(k - 1):
            i, j = sorder[q], sorder[q + 1]
            ok = ok and self.slo[j] > self.slo[i] and self.shi[j] > self.shi[i]
            if q + 2 < k:
                ok = ok and self.shi[i] <= self.slo[sorder[q + 2]]
            if self.slo[j] < self.shi[i]:  # the overlap [slo_j, shi_i)
                ok = ok and self.slo[j] >= peak[i] and self.shi[i] - 1 <= peak[j]
        cross = np.zeros(k, dtype=np.int64)
        slope = np.zeros((2, k))
        if not ok:
            return False, peak, sorder, cross, slope, cpre
        for q in range(k - 1):
            i, j = sorder[q], sorder[q + 1]
            a, b = self.slo[j], self.shi[i]
            above = np.nonzero(cg[j, a:b] > cg[i, a:b])[0] if a < b else np.zeros(0)
            cross[q] = a + int(above[0]) if above.size else b
        for i in range(k):
            a, b, p = self.slo[i], self.shi[i], peak[i]
            if cg[i, p] - cg[i, a] > 1e-9:
                slope[0, i] = (p - a) / (cg[i, p] - cg[i, a])
            if cg[i, p] - cg[i, b - 1] > 1e-9:
                slope[1, i] = (b - 1 - p) / (cg[i, p] - cg[i, b - 1])
        x = self.grid
        for i in range(k):
            cpre[0:2, i] = _exact_prefix(cg[i])
            cpre[2:4, i] = _exact_prefix(x * cg[i])
        cpre[0, k] = np.arange(n + 1, dtype=np.float64)
        cpre[2:4, k] = _exact_prefix(x)
        return True, peak, sorder, cross, slope, cpre

    def _system_arrays(self, form, pieces=True):
        """The kernel's arguments that describe the system, packed in its order (built once
        per form: looking up and passing thirty arrays on every call costs more than a row's
        inference). ``pieces=False``: the exact centroid sums the grid points
        (the path the other type-reductions take; the tests compare the two)."""
        if form == _kernels.FORM_COS:
            ccent, corder, ccent_r, corder_r = self.centres()
            if not self.cons_t2:  # type-1 consequents: the right ends are the left ends
                ccent_r, corder_r = ccent, corder
        else:  # the centroid form reads no centres: placeholders of the right shape
            k = self.cgrid.shape[0]
            ccent = ccent_r = np.zeros(k)
            corder = corder_r = np.arange(k, dtype=np.int64)
        if self._piece_arrays is None:
            self._piece_arrays = self._pieces()
        ok, peak, sorder, cross, slope, cpre = self._piece_arrays
        ok = ok and pieces and form == _kernels.FORM_CENTROID and not self.is_t1
        if form == _kernels.FORM_CENTROID:  # (the centroid form reads no centres)
            ccent, ccent_r = slope
        return (
            np.stack([self.ulo, self.uhi]),
            np.stack([self.set_var, self.code_u, self.mod_u, self.code_l, self.mod_l]),
            np.stack([self.par_u, self.par_l]),
            np.stack([self.plx, self.ply]),
            self.ante, self.weight, self.cons, self.grid,
            self._packed_grid(cpre),
            np.stack([self.slo, self.shi, corder, corder_r, peak, sorder, cross]),
            np.stack([ccent, ccent_r]),
            np.array([self.is_t1, self.and_prod, self.imp_prod, self.cons_t2, ok],
                     dtype=np.int64),
        )

    def _packed_grid(self, cpre):
        """The kernel's ``cgrid``: upper and lower consequent MFs on the grid (padded by a
        row and a column) and the prefix sums ``cpre``."""
        k, n = self.cgrid.shape
        out = np.zeros((6, k + 1, n + 1))
        out[0, :k, :n] = self.cgrid
        out[1, :k, :n] = self.cgrid_l if self.cons_t2 else self.cgrid
        out[2:6] = cpre
        return out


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


def input_rows(x, system, n_inputs: int | None = None) -> np.ndarray:
    """Inputs as a C-contiguous float64 array (n, n_inputs) (one row for a 1-D ``x``), or a
    one-line error naming the expected columns. (Cheap on purpose: it runs on every call.)"""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 1:
        x = x[None]
    if n_inputs is None:
        n_inputs = len(system.inputs)
    if x.ndim != 2 or x.shape[1] != n_inputs:
        raise FloatsError(
            f"x: expected shape (n, {n_inputs}) with columns "
            f"{', '.join(system.input_names)}, got {x.shape}"
        )
    if not x.flags.c_contiguous:
        x = np.ascontiguousarray(x)
    return x


def compile_system(system) -> CompiledSystem:
    return CompiledSystem(system)

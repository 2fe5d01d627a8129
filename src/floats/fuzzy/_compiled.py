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
                                         _kernels.ALG_EXACT, res)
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
        _kernels.infer(x, form, alg, no_fire, y, yl, yr, *arrays)

    def _system_arrays(self, form):
        """The kernel's arguments that describe the system, packed in its order (built once
        per form: looking up and passing thirty arrays on every call costs more than a row's
        inference)."""
        if form == _kernels.FORM_COS:
            ccent, corder, ccent_r, corder_r = self.centres()
            if not self.cons_t2:  # type-1 consequents: the right ends are the left ends
                ccent_r, corder_r = ccent, corder
        else:  # the centroid form reads no centres: placeholders of the right shape
            k = self.cgrid.shape[0]
            ccent = ccent_r = np.zeros(k)
            corder = corder_r = np.arange(k, dtype=np.int64)
        cgrid_l = self.cgrid_l if self.cons_t2 else self.cgrid
        return (
            np.stack([self.ulo, self.uhi]),
            np.stack([self.set_var, self.code_u, self.mod_u, self.code_l, self.mod_l]),
            np.stack([self.par_u, self.par_l]),
            np.stack([self.plx, self.ply]),
            self.ante, self.weight, self.cons, self.grid,
            np.stack([self.cgrid, cgrid_l]),
            np.stack([self.slo, self.shi, corder, corder_r]),
            np.stack([ccent, ccent_r]),
            np.array([self.is_t1, self.and_prod, self.imp_prod, self.cons_t2], dtype=np.int64),
        )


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

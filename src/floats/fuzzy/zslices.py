"""General type-2 inference with zSlices (Wagner & Hagras, "Toward general type-2 fuzzy logic
systems based on zSlices", IEEE TFS 18(4), 2010), on top of the IT2 engine.

A system with :class:`~floats.fuzzy.sets.ZSlices` sets (K slices each) is K interval type-2
systems of the same shape: slice system k replaces every zSlices set by its slice k (sets
without zSlices are the same in every slice system: an IT2 set is a general type-2 set whose
secondary grade is 1 on its whole footprint, so every cut of it is itself). Each slice system
runs through the compiled IT2 kernel on the whole batch (K kernel calls), giving per row the
slice centroid interval [yl_k, yr_k] and its crisp value y_k.

The type-reduced set of the general type-2 system is the type-1 set over the output whose
membership at y is the largest z_k with y in [yl_k, yr_k] (the union of the slices' centroid
intervals raised to their z levels). Its crisp output, as in Wagner & Hagras and their Juzzy
toolkit, is the z-weighted mean of the slice outputs:

    y = sum_k z_k y_k / sum_k z_k,      z_k = (k + 1) / K,

and floats reports yl, yr as the same weighted means of yl_k, yr_k. Slices in which no rule
fires are left out of the means (their z weight too); if no slice fires the answer is the
system's ``no_fire``; a row with a NaN input gives NaN. With K = 1 the single slice has z = 1
and the answer is the IT2 system's, bit for bit.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numba import njit

from floats.errors import FloatsError
from floats.fuzzy import _kernels
from floats.fuzzy.sets import Term, ZSlices
from floats.fuzzy.system import Inference

__all__ = ["ZSliceSystem", "slice_system", "SliceResult"]


def slice_system(system, k: int):
    """The IT2 system of slice k (0-based): every zSlices set replaced by its slice k."""

    def var(v):
        if not any(isinstance(t.mf, ZSlices) for t in v.terms):
            return v
        terms = tuple(Term(t.label, t.mf.slices[k]) if isinstance(t.mf, ZSlices) else t
                      for t in v.terms)
        return replace(v, terms=terms)

    return replace(system, inputs=tuple(var(v) for v in system.inputs), output=var(system.output))


class SliceResult:
    """Per-slice results of a batch: ``z`` (K,), and ``y``, ``yl``, ``yr`` of shape (K, n)
    (NaN where the slice fired no rule)."""

    def __init__(self, z, y, yl, yr):
        self.z = z
        self.y = y
        self.yl = yl
        self.yr = yr


@njit(cache=True, error_model="numpy")
def _combine(z, ys, yls, yrs, x, no_fire, out_y, out_yl, out_yr):
    """Per row: the z-weighted means of the fired slices' y, yl, yr (a slice that fired no
    rule has y = NaN); NaN yl of a fired slice (point methods) -> NaN yl, yr; no slice fired ->
    no_fire; a NaN input -> NaN."""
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
def _infer_slices(x, ulo, uhi, set_var, code_u, mod_u, par_u, code_l, mod_l, par_l, plx, ply,
                  ante, weight, cons, grid, cgrid, slo, shi, ccent, corder, is_t1, and_prod,
                  imp_prod, form, alg, cons_t2, cgrid_l, ccent_r, corder_r, ys, yls, yrs):
    """Every slice system through the IT2 kernel in one compiled call (the per-slice arrays
    are stacked on a leading axis; rules, universes and the output grid are shared)."""
    for k in range(ys.shape[0]):
        _kernels.infer(
            x, ulo, uhi, set_var, code_u[k], mod_u[k], par_u[k], code_l[k], mod_l[k], par_l[k],
            plx[k], ply[k], ante, weight, cons, grid, cgrid[k], slo[k], shi[k], ccent[k],
            corder[k], is_t1[k], and_prod, imp_prod, form, alg, np.nan, ys[k], yls[k], yrs[k],
            cons_t2[k], cgrid_l[k], ccent_r[k], corder_r[k],
        )


def _stack(parts, name, fill=None):
    arrs = []
    for c in parts:
        a = getattr(c, name)
        if fill is not None and a.size == 0:
            a = getattr(c, fill)
        arrs.append(a)
    if arrs[0].ndim == 1 and len({a.shape for a in arrs}) > 1:  # piecewise points: pad
        n = max(a.shape[0] for a in arrs)
        arrs = [np.concatenate([a, np.zeros(n - a.shape[0], a.dtype)]) for a in arrs]
    return np.ascontiguousarray(np.stack(arrs))


class ZSliceSystem:
    """The compiled form of a general type-2 system: one compiled IT2 system per slice."""

    def __init__(self, system):
        from floats.fuzzy._compiled import compile_system

        self.system = system
        self.n_slices = system.zslices
        self.z = np.array([(k + 1) / self.n_slices for k in range(self.n_slices)])
        self.n_inputs = len(system.inputs)
        self.no_fire = float(system.no_fire_value)
        self.parts = [compile_system(slice_system(system, k)) for k in range(self.n_slices)]
        p0 = self.parts[0]
        self.shared = (p0.ulo, p0.uhi, p0.set_var)
        st = {n: _stack(self.parts, n) for n in (
            "code_u", "mod_u", "par_u", "code_l", "mod_l", "par_l", "plx", "ply", "cgrid",
            "slo", "shi", "ccent", "corder")}
        st["cgrid_l"] = _stack(self.parts, "cgrid_l", fill="cgrid")  # unused where T1
        st["ccent_r"] = _stack(self.parts, "ccent_r", fill="ccent")
        st["corder_r"] = _stack(self.parts, "corder_r", fill="corder")
        self.stacked = st
        self.is_t1 = np.array([c.is_t1 for c in self.parts])
        self.cons_t2 = np.array([c.cons_t2 for c in self.parts])
        for c in self.parts[1:]:  # what the slices share must really be shared
            for n in ("ulo", "uhi", "set_var", "ante", "weight", "cons", "grid"):
                if not np.array_equal(getattr(c, n), getattr(p0, n)):
                    raise FloatsError(f"zslices: slice systems differ in {n} (internal error)")

    def _rows(self, x):
        from floats.fuzzy._compiled import input_rows

        return input_rows(x, self.system)

    def _slices(self, x, type_reduction):
        p0 = self.parts[0]
        form, alg = p0.default_tr if type_reduction is None else p0.parse(type_reduction)
        n = x.shape[0]
        ys = np.empty((self.n_slices, n))
        yls = np.empty((self.n_slices, n))
        yrs = np.empty((self.n_slices, n))
        if self.n_slices == 1:
            # the IT2 system's own kernel call: K = 1 is the IT2 answer bit for bit (the same
            # code compiled inside _infer_slices may round the last bit differently, e.g.
            # where LLVM fuses a multiply-add)
            p0.run(x, form, alg, np.nan, ys[0], yls[0], yrs[0])
            return ys, yls, yrs
        st = self.stacked
        ulo, uhi, set_var = self.shared
        # no_fire = NaN inside: it marks a slice in which no rule fired
        _infer_slices(x, ulo, uhi, set_var, st["code_u"], st["mod_u"], st["par_u"],
                      st["code_l"], st["mod_l"], st["par_l"], st["plx"], st["ply"], p0.ante,
                      p0.weight, p0.cons, p0.grid, st["cgrid"], st["slo"], st["shi"],
                      st["ccent"], st["corder"], self.is_t1, p0.and_prod, p0.imp_prod, form,
                      alg, self.cons_t2, st["cgrid_l"], st["ccent_r"], st["corder_r"],
                      ys, yls, yrs)
        return ys, yls, yrs

    def evaluate_slices(self, x, type_reduction=None) -> SliceResult:
        """Per-slice outputs of the batch (a slice in which no rule fired has NaN)."""
        x = self._rows(x)
        ys, yls, yrs = self._slices(x, type_reduction)
        return SliceResult(self.z, ys, yls, yrs)

    def evaluate(self, x, type_reduction=None) -> Inference:
        x = self._rows(x)
        ys, yls, yrs = self._slices(x, type_reduction)
        n = x.shape[0]
        y = np.empty(n)
        yl = np.empty(n)
        yr = np.empty(n)
        _combine(self.z, ys, yls, yrs, x, self.no_fire, y, yl, yr)
        return Inference(y, yl, yr)

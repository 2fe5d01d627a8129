"""Plots of fuzzy systems (matplotlib, imported lazily): a variable's sets with IT2 footprints
shaded between lower and upper MF, and the control surface of a two-input system."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from floats.errors import FloatsError
from floats.fuzzy.sets import ZSlices, upper_lower

__all__ = ["plot_variable", "plot_surface", "plot_system", "plot_zslices"]


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        try:
            matplotlib.use("Agg", force=False)
        except Exception:  # pragma: no cover - an interactive backend is already running
            pass
    import matplotlib.pyplot as plt

    return plt


def plot_variable(var, ax=None, n: int = 1001, title: str | None = None):
    """Draw every set of ``var`` over its universe; an IT2 set is its footprint (shaded between
    the lower and the upper MF) with both MFs drawn. Returns the axes."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 3.2))
    lo, hi = var.universe
    xs = np.linspace(lo, hi, n)
    colors = plt.rcParams["axes.prop_cycle"].by_key().get("color", ["C0"])
    gt2 = False
    for i, t in enumerate(var.terms):
        c = colors[i % len(colors)]
        if isinstance(t.mf, ZSlices):
            gt2 = True
            _draw_zslices(ax, t.mf, xs, c, t.label)
            continue
        up, low = upper_lower(t.mf, xs)
        if t.is_type2:
            ax.fill_between(xs, low, up, color=c, alpha=0.25, linewidth=0)
            ax.plot(xs, up, color=c, linewidth=1.4, label=t.label)
            ax.plot(xs, low, color=c, linewidth=1.0, linestyle="--")
        else:
            ax.plot(xs, up, color=c, linewidth=1.4, label=t.label)
    ax.set_xlim(lo, hi)
    ax.set_ylim(-0.02, 1.05)
    ax.set_xlabel(var.name)
    ax.set_ylabel("membership")
    if title is None:
        title = f"{var.name}: sets"
        if gt2:
            title += " (general T2: zSlice footprints stacked, darker = higher z)"
        elif var.is_type2:
            title += " (IT2: footprints shaded, lower MF dashed)"
    ax.set_title(title)
    ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize="small", frameon=False)
    return ax


def _draw_zslices(ax, mf, xs, color, label):
    """Stacked footprints of a zSlices set: slice k (at z_k) shaded with opacity growing with
    z_k, so the overlapping fills darken toward the z = 1 slice; its upper and lower MFs are
    drawn as lines."""
    for k, (sl, z) in enumerate(zip(mf.slices, mf.z)):
        up, low = upper_lower(sl, xs)
        ax.fill_between(xs, low, up, color=color, alpha=0.08 + 0.3 * z, linewidth=0)
        if k == 0:
            ax.plot(xs, up, color=color, linewidth=1.4, label=f"{label} (K={mf.n})")
            ax.plot(xs, low, color=color, linewidth=0.8, linestyle="--")
    up, low = upper_lower(mf.slices[-1], xs)
    ax.plot(xs, up, color=color, linewidth=0.9, linestyle=":")
    if np.any(low != up):
        ax.plot(xs, low, color=color, linewidth=0.9, linestyle=":")


def plot_zslices(mf, universe, ax=None, n: int = 1001, title: str | None = None):
    """3-D view of one zSlices set: each slice's footprint as a band at height z_k over
    (x, primary membership). Returns the axes."""
    plt = _plt()
    if not isinstance(mf, ZSlices):
        raise FloatsError("plot_zslices: expected a zSlices (general type-2) set")
    if ax is None:
        fig = plt.figure(figsize=(7, 5))
        ax = fig.add_subplot(projection="3d")
    xs = np.linspace(universe[0], universe[1], n)
    cmap = plt.get_cmap("viridis")
    for sl, z in zip(mf.slices, mf.z):
        up, low = upper_lower(sl, xs)
        col = cmap(z)
        ax.plot(xs, up, np.full_like(xs, z), color=col, linewidth=1.2)
        ax.plot(xs, low, np.full_like(xs, z), color=col, linewidth=1.0, linestyle="--")
        for i in range(0, n, max(1, n // 120)):
            ax.plot([xs[i], xs[i]], [low[i], up[i]], [z, z], color=col, alpha=0.35,
                    linewidth=0.8)
    ax.set_xlabel("x")
    ax.set_ylabel("primary membership u")
    ax.set_zlabel("secondary grade z")
    ax.set_zlim(0, 1.05)
    ax.set_title(title or f"zSlices set, K = {mf.n}")
    return ax


def surface(system, n: int = 61, type_reduction: str | None = None):
    """(X0, X1, Y) grids of the output of a two-input system over its input universes."""
    if len(system.inputs) != 2:
        raise FloatsError(f"surface: needs a two-input system, this one has {len(system.inputs)}")
    (a0, b0), (a1, b1) = system.inputs[0].universe, system.inputs[1].universe
    g0, g1 = np.meshgrid(np.linspace(a0, b0, n), np.linspace(a1, b1, n))
    y = system.evaluate(np.column_stack([g0.ravel(), g1.ravel()]), type_reduction).y
    return g0, g1, y.reshape(g0.shape)


def plot_surface(system, ax=None, n: int = 61, type_reduction: str | None = None):
    """3-D control surface of a two-input system. Returns the axes."""
    plt = _plt()
    if ax is None:
        fig = plt.figure(figsize=(6.4, 5))
        ax = fig.add_subplot(projection="3d")
    g0, g1, y = surface(system, n, type_reduction)
    ax.plot_surface(g0, g1, y, cmap="viridis", linewidth=0, antialiased=True)
    ax.set_xlabel(system.inputs[0].name)
    ax.set_ylabel(system.inputs[1].name)
    ax.set_zlabel(system.output.name)
    kind = ("general T2" if system.zslices else "IT2") if system.is_type2 else "T1"
    tr = type_reduction or (system.type_reduction if system.is_type2 else system.defuzzification)
    ax.set_title(f"control surface ({kind}, {tr})")
    return ax


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "var"


def plot_system(system, out_dir, type_reduction: str | None = None, dpi: int = 120) -> list[Path]:
    """Write one PNG per variable (``sets_<name>.png``) and, for a two-input system, the control
    surface (``surface.png``) into ``out_dir``. Returns the paths written."""
    plt = _plt()
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FloatsError(f"--out: cannot create directory {out} ({exc})") from None
    paths = []
    for i, var in enumerate((*system.inputs, system.output)):
        fig, ax = plt.subplots(figsize=(8, 3.2))
        role = "output" if i == len(system.inputs) else "input"
        plot_variable(var, ax)
        ax.set_title(f"{role} {ax.get_title()}")
        fig.tight_layout()
        p = out / f"sets_{_safe(var.name)}.png"
        if p in paths:  # two names that sanitise alike
            p = out / f"sets_{_safe(var.name)}_{i}.png"
        fig.savefig(p, dpi=dpi)
        plt.close(fig)
        paths.append(p)
    if len(system.inputs) == 2:
        fig = plt.figure(figsize=(6.4, 5))
        ax = fig.add_subplot(projection="3d")
        plot_surface(system, ax, type_reduction=type_reduction)
        fig.tight_layout()
        p = out / "surface.png"
        fig.savefig(p, dpi=dpi)
        plt.close(fig)
        paths.append(p)
    return paths

"""The figures of docs/designs.md: the shipped T1 designs' sets, control surfaces, step responses,
and the two de definitions around a waypoint switch.

    python benchmarks/design_figures.py [--out docs/figures]

writes design_sets.png, design_surface.png, design_step.png and de_switch.png (a few seconds).
Every run is Tracksail boat, wind A (steady: from 180 deg at 7 m/s, so nothing but the controller
moves the heading), 1 Hz, exact readings unless a label says otherwise.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from floats.control import ControllerSpec, RunSetup, simulate
from floats.control.designs import load_design
from floats.fuzzy import fou_shift
from floats.fuzzy.plot import _plt, plot_variable
from floats.sim.courses import Course

DESIGNS = ("tuned", "weaving")
STEP_DEG = 20.0


def step_course(step_deg: float = STEP_DEG) -> Course:
    """A 60 m straight leg north, then a waypoint 2 km away at ``step_deg`` to the right: the
    desired heading steps by ``step_deg`` at the waypoint switch (with de = "error", the kick)."""
    a = math.radians(step_deg)
    return Course(name=f"step-{step_deg:g}", waypoints=((0.0, 60.0), (
        2000.0 * math.sin(a), 60.0 + 2000.0 * math.cos(a))))


def _sail(spec, course, readings="exact", time_limit_s=600.0):
    (r,) = simulate(spec, [RunSetup(course, "A", 0)], keep_trace=True, readings=readings,
                    time_limit_s=time_limit_s)
    tr = r.trace
    k = int(np.nonzero(np.diff(tr["waypoint_index"]))[0][0] + 1)  # the first switch
    return tr, k


def fig_sets(out: Path) -> Path:
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(13, 5.6))
    for row, design in zip(axes, DESIGNS):
        system = load_design(design)
        for ax, var in zip(row, (*system.inputs, system.output)):
            plot_variable(var, ax=ax, title=f"{design}: {var.name}")
            if ax is not row[-1]:
                ax.get_legend().remove()
    fig.tight_layout()
    p = out / "design_sets.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def fig_surface(out: Path) -> Path:
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.4))
    for col, design in enumerate(DESIGNS):
        system = load_design(design)
        n = 121
        e = np.linspace(-180.0, 180.0, n)
        de = np.linspace(*system.inputs[1].universe, n)
        ge, gd = np.meshgrid(e, de)
        y = system.evaluate(np.column_stack([ge.ravel(), gd.ravel()])).y.reshape(ge.shape)
        lim = float(np.max(np.abs(y)))
        ax = axes[0, col]
        im = ax.pcolormesh(ge, gd, y, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="auto")
        ax.contour(ge, gd, y, levels=[-10, 0, 10], colors="k", linewidths=0.6)
        fig.colorbar(im, ax=ax, label="du (deg per step)")
        ax.set_xlabel("e (deg)")
        ax.set_ylabel("de (deg per step)")
        ax.set_title(f"{design}: T1 surface du(e, de), contours at du = 0, ±10")
        ax = axes[1, col]
        x = np.linspace(-60.0, 60.0, 481)
        rows = np.column_stack([x, np.zeros_like(x)])
        for fou, style in ((0, "-"), (10, "--"), (20, ":")):
            s = system if fou == 0 else fou_shift(system, fou)
            slope = float(s.evaluate(np.array([[1.0, 0.0]])).y[0])
            ax.plot(x, s.evaluate(rows).y, style,
                    label=("T1" if fou == 0 else f"IT2 FOU {fou}") + f": du(1, 0) = {slope:.2f}")
        ax.set_xlabel("e (deg), de = 0")
        ax.set_ylabel("du (deg per step)")
        ax.set_title(f"{design}: du(e, 0), the gain near e = 0")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.tight_layout()
    p = out / "design_surface.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def fig_step(out: Path) -> Path:
    plt = _plt()
    course = step_course()
    cases = [(ControllerSpec("t1"), "exact", "tuned T1", "C0", "-"),
             (ControllerSpec("t1", design="weaving"), "exact", "weaving T1", "C3", "-"),
             (ControllerSpec("t1", design="weaving"), "tracksail", "weaving T1, tracksail readings",
              "C3", ":"),
             (ControllerSpec("it2", fou=20, design="weaving"), "exact", "weaving IT2 FOU 20", "C2",
              "-")]
    fig, (ax_h, ax_r) = plt.subplots(2, 1, figsize=(9, 6.4), sharex=True)
    for spec, readings, label, color, style in cases:
        tr, k = _sail(spec, course, readings, time_limit_s=120.0)
        t = tr["time_s"] - tr["time_s"][k]
        m = (t >= -3) & (t <= 45)
        ax_h.step(t[m], tr["heading_deg"][m], where="post", color=color, linestyle=style,
                  label=label)
        ax_r.step(t[m], tr["rudder_deg"][m], where="post", color=color, linestyle=style,
                  label=label)
    ax_h.axhline(STEP_DEG, color="k", linewidth=0.8, linestyle="--", label="desired (after)")
    ax_h.set_ylabel("heading (deg)")
    ax_h.set_title(f"{STEP_DEG:g} deg step in desired heading at a waypoint switch (t = 0), "
                   "wind A, 1 Hz, de = error")
    ax_h.legend(fontsize="small", ncol=2, loc="lower right")
    ax_r.axhspan(-10, 10, color="0.85", zorder=0)
    ax_r.text(-2.8, 11, "|rudder| < 10: no turn", fontsize="small", va="bottom")
    ax_r.set_ylabel("rudder (deg)")
    ax_r.set_xlabel("time since the switch (s)")
    for ax in (ax_h, ax_r):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    p = out / "design_step.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def fig_de(out: Path) -> Path:
    plt = _plt()
    course = "single-100"  # one switch, a bearing jump of 21.8 deg
    fig, axes = plt.subplots(3, 2, figsize=(11, 7.6), sharex=True)
    for col, design in enumerate(DESIGNS):
        for de, color in (("error", "C3"), ("heading", "C0")):
            tr, k = _sail(ControllerSpec("t1", design=design, de=de), course)
            t = tr["time_s"] - tr["time_s"][k]
            m = (t >= -5) & (t <= 25)
            for ax, f in zip(axes[:, col], ("e_deg", "de_deg", "rudder_deg")):
                ax.step(t[m], tr[f][m], where="post", color=color, label=f'de = "{de}"')
        axes[0, col].set_title(f"{design} T1, {course}, wind A (the switch at t = 0)")
        for ax, name in zip(axes[:, col], ("e (deg)", "de (deg per step)", "rudder (deg)")):
            ax.set_ylabel(name)
            ax.grid(alpha=0.3)
            ax.axvline(0.0, color="k", linewidth=0.6)
        axes[0, col].legend(fontsize="small")
        axes[-1, col].set_xlabel("time since the switch (s)")
    fig.tight_layout()
    p = out / "de_switch.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/figures", help="directory for the PNGs")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for f in (fig_sets, fig_surface, fig_step, fig_de):
        print(f(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Figures: force-displacement curves and the jump time response (matplotlib, no screen needed).

Plotting only: every function takes results that were computed elsewhere.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import ArrayLike  # noqa: E402

from tmpjump.simulation.solver import JumpResult  # noqa: E402
from tmpjump.file_io import atomic_path  # noqa: E402


def force_curve_figure(
    curves: Sequence[tuple[str, ArrayLike, ArrayLike]],
    path: str | Path,
    *,
    title: str = "Force-displacement",
    equivalent_linear: bool = True,
) -> Path:
    """Plot labelled force curves (u in m, F in N) with their equivalent linear springs.

    Parameters
    ----------
    curves : sequence of (label, u, F)
        Compression (m) and force (N) arrays, from 0 to u_max.
    path : str or Path
        PNG file to write.
    equivalent_linear : bool
        Draw the line from the origin to (u_max, F(u_max)) for each curve (Fig. 2c / 5 style).
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for i, (label, u, F) in enumerate(curves):
        u_mm = np.asarray(u) * 1e3
        F = np.asarray(F)
        line, = ax.plot(u_mm, F, lw=2, label=label)
        if equivalent_linear:
            ax.plot([0, u_mm[-1]], [0, F[-1]], ls="--", color=line.get_color(), lw=1,
                    label=f"{label}: equivalent linear")
    ax.set_xlabel("compression u [mm]")
    ax.set_ylabel("force F [N]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def parts_figure(u: ArrayLike, curves: dict[str, ArrayLike], path: str | Path, *, title: str) -> Path:
    """Several force curves over the same compressions (u in m, F in N); names with 'without' dashed."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    u_mm = np.asarray(u) * 1e3
    for label, F in curves.items():
        ax.plot(u_mm, np.asarray(F), lw=1.2 if "without" in label else 2, ls="--" if "without" in label else "-",
                label=label)
    ax.axhline(0, color="k", lw=0.6)
    ax.axvline(0, color="k", lw=0.6)
    ax.set_xlabel("compression u [mm] (negative: tension)")
    ax.set_ylabel("force F [N]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def jump_figure(result: JumpResult, path: str | Path, *, linear: JumpResult | None = None,
                title: str = "Release jump") -> Path:
    """The paper's time-response figure: y1, y2 and the centre of gravity against time.

    Lift-off and landing are marked, airtime and clearance annotated; the equivalent linear
    jumper, if given, is drawn thin.
    """
    sim = result.simulation
    t = np.linspace(0.0, sim.segments[-1].t[-1], 1500)
    x, _ = sim.sample(t)
    j = sim.system.jumper
    cg = (j.m1 * x[0] + j.m2 * x[2]) / (j.m1 + j.m2)
    fig, ax = plt.subplots(figsize=(7.0, 5.2))
    ax.plot(t, x[2] * 1e3, lw=2, label="upper mass y2")
    ax.plot(t, x[0] * 1e3, lw=2, label="lower mass y1")
    ax.plot(t, cg * 1e3, lw=1.5, ls="-.", label="centre of gravity")
    if linear is not None:
        tl = np.linspace(0.0, linear.simulation.segments[-1].t[-1], 1500)
        xl, _ = linear.simulation.sample(tl)
        ax.plot(tl, xl[0] * 1e3, lw=1, color="gray", label="lower mass, equivalent linear")
    # Labels beside their lines, inside the axes: the landing ends the time axis, so its label
    # goes to the left of its line (to the right it was cut off at the figure's edge).
    for te, name, dx, ha in ((result.t_liftoff, "lift-off", 3, "left"), (result.t_landing, "landing", -3, "right")):
        ax.axvline(te, color="k", lw=0.8, ls=":")
        ax.annotate(name, (te, ax.get_ylim()[1]), xytext=(dx, -12), textcoords="offset points", fontsize=8,
                    ha=ha)
    ax.annotate("", xy=(result.t_landing, -15), xytext=(result.t_liftoff, -15),
                arrowprops=dict(arrowstyle="<->"))
    ax.text(0.5 * (result.t_liftoff + result.t_landing), -12, f"airtime {result.airtime:.3f} s",
            ha="center", va="bottom", fontsize=9)
    ax.axhline(result.clearance * 1e3, color="C1", lw=0.8, ls="--")
    ax.text(t[-1], result.clearance * 1e3, f"clearance {result.clearance * 1e3:.1f} mm",
            ha="right", va="bottom", fontsize=9, color="C1")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("height [mm]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    # below the axes: inside, it covered the landing label and the curves
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False)
    return _save(fig, path)


def _save(fig: "plt.Figure", path: str | Path) -> Path:
    """Write the figure atomically, in the format its name's extension says (permissions as any file)."""
    path = Path(path)
    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=120, format=path.suffix.lstrip(".") or "png")
    finally:
        plt.close(fig)
    return path

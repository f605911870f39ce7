"""Figures of the design studies, in the style of the paper's Fig. 8 and Fig. 9 (matplotlib, no screen).

Plotting only: the data come from :mod:`tmpjump.studies.sweep` (the commands assemble them). Every
figure is written atomically (:func:`tmpjump.file_io.atomic_path`).
"""

from __future__ import annotations

from pathlib import Path
import math
from typing import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import ArrayLike  # noqa: E402

from tmpjump.model.bellow_force import force  # noqa: E402
from tmpjump.file_io import atomic_path  # noqa: E402
from tmpjump.studies.sweep import PARAMETERS, PointResult  # noqa: E402


def _save(fig: "plt.Figure", path: str | Path) -> Path:
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format=Path(path).suffix.lstrip(".") or "png")
    plt.close(fig)
    return Path(path)


def force_curves_figure(curves: Sequence[tuple[str, ArrayLike, ArrayLike]], path: str | Path, *,
                        title: str = "TMP force-displacement") -> Path:
    """Fig. 8 style: one compression force curve per design, from 0 to its u_max.

    Parameters
    ----------
    curves : sequence of (label, u, F)
        Compression (m) and force (N); the label names the design (and its R_n).
    path : path
        PNG file.
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    colours = plt.cm.viridis(np.linspace(0.0, 0.9, max(1, len(curves))))
    for (label, u, F), colour in zip(curves, colours):
        ax.plot(np.asarray(u) * 1e3, np.asarray(F), lw=1.8, color=colour, label=label)
    ax.set_xlabel("compression u [mm]")
    ax.set_ylabel("force F [N]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2 if len(curves) > 6 else 1)
    return _save(fig, path)


def jump_trends_figure(x_label: str, x: ArrayLike, series: Mapping[str, Mapping[str, ArrayLike]],
                       path: str | Path, *, title: str = "Jumping performance") -> Path:
    """Fig. 9 style: airtime, clearance and their ratios to the equivalent linear spring against a parameter.

    Parameters
    ----------
    x_label : str
        The parameter and its unit.
    x : array_like
        Parameter values.
    series : mapping
        Group label (one line per group, e.g. per value of a second parameter; ``""`` for one)
        -> mapping with ``airtime``, ``airtime_linear``, ``clearance``, ``clearance_linear``,
        ``airtime_ratio``, ``clearance_ratio`` (SI, NaN where a design failed).
    """
    fig, axes = plt.subplots(3, 1, figsize=(6.0, 8.4), sharex=True)
    xs = np.asarray(x, dtype=float)
    for k, (group, s) in enumerate(series.items()):
        colour = f"C{k % 10}"
        tag = f" ({group})" if group else ""
        axes[0].plot(xs, np.asarray(s["airtime"]), "o-", color=colour, label=f"TMP{tag}")
        axes[0].plot(xs, np.asarray(s["airtime_linear"]), "s--", color=colour, mfc="none", label=f"linear{tag}")
        axes[1].plot(xs, np.asarray(s["clearance"]) * 1e3, "o-", color=colour, label=f"TMP{tag}")
        axes[1].plot(xs, np.asarray(s["clearance_linear"]) * 1e3, "s--", color=colour, mfc="none",
                     label=f"linear{tag}")
        axes[2].plot(xs, np.asarray(s["airtime_ratio"]), "o-", color=colour, label=f"airtime{tag}")
        axes[2].plot(xs, np.asarray(s["clearance_ratio"]), "^:", color=colour, label=f"clearance{tag}")
    axes[0].set_ylabel("airtime [s]")
    axes[1].set_ylabel("clearance [mm]")
    axes[2].set_ylabel("TMP / equivalent linear")
    axes[2].axhline(1.0, color="k", lw=0.6)
    axes[2].set_xlabel(x_label)
    axes[0].set_title(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    return _save(fig, path)


def sample_scatter_figure(columns: Mapping[str, ArrayLike], metrics: Mapping[str, ArrayLike],
                          path: str | Path, *, title: str = "Random designs") -> Path:
    """Each metric against each sampled parameter (one column per parameter, one row per metric)."""
    names, rows = list(columns), list(metrics)
    fig, axes = plt.subplots(len(rows), len(names), figsize=(2.6 * len(names) + 1, 2.2 * len(rows) + 0.6),
                             squeeze=False, sharey="row")
    for i, metric in enumerate(rows):
        y = np.asarray(metrics[metric], dtype=float)
        for j, name in enumerate(names):
            ax = axes[i][j]
            ax.plot(np.asarray(columns[name], dtype=float), y, ".", ms=4, alpha=0.7)
            ax.grid(True, alpha=0.3)
            if i == len(rows) - 1:
                ax.set_xlabel(name)
            if j == 0:
                ax.set_ylabel(metric)
    fig.suptitle(title)
    return _save(fig, path)


# -- the figures of a sweep (data from tmpjump.studies.sweep results) -------------------------------
def _series(rows: Sequence[PointResult]) -> dict[str, np.ndarray]:
    get = {"airtime": "airtime_s", "airtime_linear": "airtime_linear_s", "clearance": "clearance_m",
           "clearance_linear": "clearance_linear_m", "airtime_ratio": "airtime_ratio",
           "clearance_ratio": "clearance_ratio"}
    return {k: np.array([r.metrics.get(v, math.nan) for r in rows]) for k, v in get.items()}


def _label(name: str, value: float) -> str:
    p = PARAMETERS[name]
    shown = f"{int(value)}" if p.integer else f"{value:g}"
    return f"{name} = {shown}" + (f" {p.unit}" if p.unit else "")


def sweep_figures(plot_dir: Path, kind: str, names: Sequence[str], rows: Sequence[PointResult]) -> list[Path]:
    """The figures of a sweep into ``plot_dir``: Fig. 8/9 style for one or two parameters, scatter plots otherwise.

    Parameters
    ----------
    plot_dir : Path
        Folder of the PNG files (``force_curves.png`` and ``jump_trends.png``, or ``scatter.png``).
    kind : str
        The sweep's kind (``"grid"`` for one parameter or a grid, else random samples).
    names : sequence of str
        The swept parameters (keys of :data:`tmpjump.studies.sweep.PARAMETERS`).
    rows : sequence of PointResult
        The sweep's results.

    Returns
    -------
    list of Path
        The files written.
    """
    written = []
    axis = lambda n: f"{n} [{PARAMETERS[n].unit}]" if PARAMETERS[n].unit else n  # noqa: E731
    if kind == "grid" and len(names) <= 2:
        curves = []
        for r in rows:
            if r.jumper is None or len(rows) > 24:
                continue
            u = np.linspace(0.0, r.jumper.u_max, 200)
            label = ", ".join(_label(n, r.point[n]) for n in names)
            rn = r.metrics.get("R_n", math.nan)
            curves.append((f"{label} (R_n = {rn:.3f})", u, force(r.jumper.design, u)))
        if curves:
            written.append(force_curves_figure(curves, plot_dir / "force_curves.png",
                                               title="Compression force per design (Fig. 8 style)"))
        first = names[0]
        if len(names) == 1:
            groups = {"": list(rows)}
        else:
            second = names[1]
            groups = {}
            for r in rows:
                groups.setdefault(_label(second, r.point[second]), []).append(r)
        xs = sorted({r.point[first] for r in rows})
        series = {}
        for g, rs in groups.items():
            by_x = {r.point[first]: r for r in rs}
            series[g] = _series([by_x[x] for x in xs])
        written.append(jump_trends_figure(axis(first), xs, series, plot_dir / "jump_trends.png",
                                          title="Jumping performance (Fig. 9 style)"))
    else:
        columns = {axis(n): [r.point[n] for r in rows] for n in names}
        s = _series(rows)
        metrics = {"airtime [s]": s["airtime"], "clearance [m]": s["clearance"],
                   "airtime ratio": s["airtime_ratio"],
                   "R_n": np.array([r.metrics.get("R_n", math.nan) for r in rows])}
        written.append(sample_scatter_figure(columns, metrics, plot_dir / "scatter.png",
                                             title=f"{len(rows)} designs"))
    return written

"""The figure of a measured load-unload test (the paper's Fig. 2b style; matplotlib, no screen).

Plotting only: the data come from :mod:`tmpjump.measurements.cycle`. Written atomically
(:func:`tmpjump.file_io.atomic_path`).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import ArrayLike  # noqa: E402

from tmpjump.measurements.cycle import CycleAnalysis  # noqa: E402
from tmpjump.file_io import atomic_path  # noqa: E402


def cycle_figure(analysis: CycleAnalysis, path: str | Path, *,
                 model: tuple[str, ArrayLike, ArrayLike] | None = None) -> Path:
    """Every cycle's loop, the averaged branches with +-1 sd, the equivalent linear spring, the model.

    Parameters
    ----------
    analysis : CycleAnalysis
        The analysed test.
    path : path
        PNG file.
    model : (label, u m, F N), optional
        A model force curve to draw over the measurement.
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for c in analysis.cycles:
        ax.plot(c.loading.u * 1e3, c.loading.F, color="tab:red", lw=0.6, alpha=0.35)
        ax.plot(c.release.u * 1e3, c.release.F, color="tab:blue", lw=0.6, alpha=0.35)
    u = analysis.grid * 1e3
    s = analysis.summary()
    for mean, sd, colour, label in ((analysis.loading_mean, analysis.loading_sd, "tab:red", "compression"),
                                    (analysis.release_mean, analysis.release_sd, "tab:blue", "release")):
        ax.plot(u, mean, color=colour, lw=1.8, label=f"{label}, mean of {len(analysis.cycles)} cycles")
        if len(analysis.cycles) > 1:
            ax.fill_between(u, mean - sd, mean + sd, color=colour, alpha=0.2, lw=0)
    u_max, F_max = s["u_max_m"]["mean"], s["F_max_N"]["mean"]
    ax.plot([0.0, u_max * 1e3], [0.0, F_max], "k--", lw=1.2, label=f"equivalent linear spring ({F_max / u_max:.4g} N/m)")
    if model is not None:
        label, mu, mF = model
        ax.plot(np.asarray(mu) * 1e3, np.asarray(mF), color="tab:green", lw=1.6, label=label)
    ax.set_xlabel("compression u [mm]")
    ax.set_ylabel("force F [N]")
    ax.set_title(f"eta = {s['eta']['mean']:.3f}, R_n release = {s['R_n_release']['mean']:.3f}, "
                 f"compression = {s['R_n_compress']['mean']:.3f}", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format=Path(path).suffix.lstrip(".") or "png")
    plt.close(fig)
    return Path(path)

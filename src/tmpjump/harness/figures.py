"""Figures of the validation report (matplotlib, no screen needed). Plotting only: every function
takes results computed by :mod:`tmpjump.harness.reference`, :mod:`tmpjump.harness.linear` or :mod:`tmpjump.harness.cosim`
and writes one PNG."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tmpjump.harness.cosim import Convergence, Demo, fitted_order, release_jumps  # noqa: E402
from tmpjump.harness.linear import OUTPUTS, SmallSignal  # noqa: E402
from tmpjump.harness.reference import FORCE_OUTPUTS, ForceGrid, JumpComparison  # noqa: E402

if TYPE_CHECKING:
    import control

MARKERS = ("o", "s", "^", "v", "D", "x")


def _save(fig: plt.Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def slug(text: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in text).strip("_")


def jump_figure(label: str, preset: str, comparisons: Sequence[JumpComparison], path: Path) -> Path:
    """y1, y2 of every interface over the reference (top) and |FMU - reference| against time (bottom)."""
    fig, (ax, ax_e) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True)
    ref = comparisons[0].reference
    t = np.linspace(0.0, ref.stop_time, 2000)
    x = ref.sample(t)
    ax.plot(t, x[0] * 1e3, "k-", lw=1.2, label="reference y1")
    ax.plot(t, x[2] * 1e3, "k--", lw=1.2, label="reference y2")
    for i, cmp in enumerate(comparisons):
        if cmp.run.result is None:
            continue
        every = max(1, cmp.t.size // 60)
        m = MARKERS[i % len(MARKERS)]
        ax.plot(cmp.t[::every], cmp.y_fmu[0][::every] * 1e3, m, ms=4, mfc="none", label=f"{cmp.run.label} y1")
        ax.plot(cmp.t[::every], cmp.y_fmu[1][::every] * 1e3, m, ms=3, label=f"{cmp.run.label} y2")
        err = np.max(cmp.error, axis=0)
        ax_e.semilogy(cmp.t, np.maximum(err, 1e-16), "-", lw=0.9, label=cmp.run.label)
    ax.set_ylabel("height [mm]")
    ax.set_title(f"{label}: release jump, preset {preset}, FMU over the reference")
    ax.legend(fontsize=7, ncol=3)
    ax_e.set_xlabel("time [s]")
    ax_e.set_ylabel("max(|y1 err|, |y2 err|) [m]")
    ax_e.legend(fontsize=7)
    ax_e.grid(True, which="both", alpha=0.3)
    return _save(fig, path)


def force_grid_figure(label: str, grids: Sequence[ForceGrid], path: Path) -> Path:
    """F over u at each u_dot (reference lines, FMU points) and the relative error of every output."""
    fig, (ax, ax_e) = plt.subplots(1, 2, figsize=(10, 4))
    for g in grids:
        if g.error is not None:
            continue
        for v in np.unique(g.u_dot):
            sel = g.u_dot == v
            ax.plot(g.u[sel] * 1e3, g.reference["F"][sel], "-", lw=0.8)
            ax.plot(g.u[sel] * 1e3, g.fmu["F"][sel], ".", ms=3)
        for name in FORCE_OUTPUTS:
            scale = np.maximum(np.abs(g.reference[name]), 1e-300)
            err = np.abs(g.fmu[name] - g.reference[name]) / scale
            ax_e.semilogy(g.u * 1e3, np.maximum(err, 1e-17), ".", ms=3, label=f"{g.preset} {g.interface} {name}")
    ax.set_xlabel("u [mm]")
    ax.set_ylabel("F [N]")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_title(f"{label}: F(u, u_dot), lines reference, dots FMU")
    ax_e.set_xlabel("u [mm]")
    ax_e.set_ylabel("relative error (1e-17 = exact)")
    ax_e.legend(fontsize=6, ncol=2)
    return _save(fig, path)


def bode_figure(label: str, signals: Sequence[SmallSignal], path: Path) -> Path:
    """The transfer functions F_ext -> u and F_ext -> y2 (curves) and the FMU's measured points."""
    import control

    scn = signals[0].scenario
    w = np.logspace(np.log10(0.3 * scn.omega_n), np.log10(3.0 * scn.omega_n), 400)
    resp = control.frequency_response(scn.system(), w)
    G = np.squeeze(resp.complex)  # (outputs, w)
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for i, name in enumerate(OUTPUTS):
        ax_m.loglog(w, np.abs(G[i]), "-", label=f"TF F_ext -> {name}")
        ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(G[i]))), "-", label=f"TF {name}")
    for j, s in enumerate(signals):
        pts = [r for r in s.sines if r.G_fmu is not None]
        if not pts:
            continue
        ww = np.array([r.excitation.omega for r in pts])
        Gm = np.array([r.G_fmu for r in pts])  # (n, outputs)
        m = MARKERS[j % len(MARKERS)]
        Gt = np.squeeze(control.frequency_response(scn.system(), ww).complex).reshape(len(OUTPUTS), -1)
        for i, name in enumerate(OUTPUTS):
            # the TF's unwrapped phase plus the measured deviation: on the curve's branch
            phase = np.interp(ww, w, np.unwrap(np.angle(G[i]))) + np.angle(Gm[:, i] / Gt[i])
            ax_m.loglog(ww, np.abs(Gm[:, i]), m, mfc="none", ms=6, label=f"FMU {s.interface} {name}")
            ax_p.semilogx(ww, np.degrees(phase), m, mfc="none", ms=6)
    ax_m.set_ylabel("gain [m/N]")
    ax_m.set_title(f"{label}: {scn.mode}, w_n = {scn.omega_n:.4g} rad/s")
    ax_m.legend(fontsize=7)
    ax_m.grid(True, which="both", alpha=0.3)
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("w [rad/s]")
    ax_p.grid(True, which="both", alpha=0.3)
    return _save(fig, path)


def response_figure(label: str, signal: SmallSignal, path: Path) -> Path:
    """The small step and the resonant sine: the FMU's du against the linear model's."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    sine = min((r for r in signal.sines if r.error is None),
               key=lambda r: abs(r.excitation.omega - signal.scenario.omega_n), default=None)
    for ax, resp, title in ((axes[0], signal.step, "step"), (axes[1], sine, "sine at w_n")):
        if resp is None or resp.error is not None:
            ax.set_title(f"{title}: failed")
            continue
        # the sine: its build-up only (the whole run has hundreds of periods)
        sel = resp.t <= (0.5 if resp.excitation.kind == "sine" else resp.t[-1])
        t = resp.t[sel]
        ax.plot(t, resp.linear[1][sel] * 1e6, "k-", lw=1.0, label="linear model (control)")
        every = max(1, t.size // 300)
        ax.plot(t[::every], resp.fmu[1][sel][::every] * 1e6, ".", ms=3, label="FMU")
        ax.set_xlabel("time after the perturbation [s]")
        ax.set_ylabel("du [um]")
        ax.set_title(f"{title}, {resp.excitation.amplitude:.3g} N")
        ax.legend(fontsize=7)
    fig.suptitle(f"{label}: {signal.mode} {signal.interface}, small-signal response")
    return _save(fig, path)


def amplitude_figure(label: str, signals: Sequence[SmallSignal], path: Path) -> Path:
    """|G_FMU/G_TF - 1| at resonance against the response amplitude: where the linear model ends."""
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for j, s in enumerate(signals):
        pts = [r for r in s.sweep if r.error is None and r.G_fmu is not None and r.G_tf is not None]
        if not pts:
            continue
        amp = np.array([abs(np.asarray(r.G_tf)[1]) * abs(r.excitation.amplitude) for r in pts])
        err = np.array([r.complex_error for r in pts])
        ax.loglog(amp * 1e3, err, MARKERS[j % len(MARKERS)] + "-", label=f"{s.interface}")
    ax.axhline(0.01, color="r", lw=0.8, ls="--", label="1 %")
    ax.set_xlabel("response amplitude |du| [mm]")
    ax.set_ylabel("|G_FMU / G_TF - 1| at w_n")
    ax.set_title(f"{label}: ground, error of the linear model vs amplitude")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def convergence_figure(label: str, studies: Sequence[Convergence], path: Path) -> Path:
    """|airtime error| and |clearance error| against the communication step, with a slope-1 guide."""
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for j, c in enumerate(studies):
        ok = np.isfinite(c.airtime_errors)
        if not np.any(ok):
            continue
        h = c.steps[ok]
        for errs, what, ls in ((c.airtime_errors[ok], "airtime [s]", "-"),
                               (c.clearance_errors[ok], "clearance [m]", "--")):
            p = fitted_order(h, errs)
            ax.loglog(h * 1e3, np.abs(errs), MARKERS[j % len(MARKERS)] + ls, label=f"{c.master} {what}, order {p:.2f}")
    if studies and np.isfinite(studies[0].airtime_errors).any():
        h = studies[0].steps
        e0 = np.nanmax(np.abs(studies[0].airtime_errors))
        ax.loglog(h * 1e3, e0 * h / h.max(), "k:", lw=0.8, label="slope 1")
    ax.set_xlabel("communication step h [ms]")
    ax.set_ylabel("|co-simulation - monolithic reference|")
    ax.set_title(f"Coupling error: {label}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def demo_figure(demo: Demo, path: Path) -> Path:
    """Heights of both masses in the repeated-jump demo: co-simulation over the reference."""
    from tmpjump.simulation.history import compress_release_cycles

    fig, (ax, ax_f) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(demo.reference_t, demo.reference_y1 * 1e3, "k-", lw=1.0, label="reference y1")
    ax.plot(demo.reference_t, demo.reference_y2 * 1e3, "k--", lw=1.0, label="reference y2")
    if demo.t.size:
        ax.plot(demo.t, demo.y1 * 1e3, "-", lw=0.8, alpha=0.8, label="co-simulation y1")
        ax.plot(demo.t, demo.y2 * 1e3, "-", lw=0.8, alpha=0.8, label="co-simulation y2")
    for f in release_jumps(demo.flights, demo.releases):
        if f is not None:
            ax.axvspan(f[0], f[1], color="C2", alpha=0.08)
    ax.set_ylabel("height [mm]")
    ax.set_title(f"Repeated jumps: {demo.label} in libcosim")
    ax.legend(fontsize=7, ncol=2)
    t = np.linspace(0.0, demo.reference_t[-1], 3000)
    hist = compress_release_cycles(**demo.ramp)
    ax_f.plot(t, [hist(x) for x in t], "C3-")
    ax_f.set_ylabel("F_ext [N]")
    ax_f.set_xlabel("time [s]")
    return _save(fig, path)


def state_space_bode_figure(system: "control.StateSpace", path: Path, title: str = "") -> Path:
    """Bode diagram (magnitude and phase of every input-output pair) of a ``control.StateSpace``."""
    import control

    # a decade either side of the nonzero poles (python-control's own choice misses resonances
    # when there are poles at 0, like the jumper's rigid-body modes)
    poles = np.abs(np.asarray(system.poles()))
    poles = poles[poles > 1e-9]
    low, high = (poles.min() / 10.0, poles.max() * 10.0) if poles.size else (1e-2, 1e2)
    response = control.frequency_response(system, np.logspace(np.log10(low), np.log10(high), 500))
    control.bode_plot(response, title=title or None)
    return _save(plt.gcf(), Path(path))

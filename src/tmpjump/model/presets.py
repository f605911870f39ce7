"""The designs and experiments of the paper's tables (MODEL.md, "Presets").

``nonlinear`` and ``linear`` are the two prototypes (Table 1, masses of Section 3, 110 mm);
``baseline`` is the Section 2 design of Fig. 2c (no masses, no eta: it has no jumper unless
the caller supplies them); ``parametric-base`` is the Section 4 base design at R_F = 0.75 with
the nonlinear prototype's masses and eta (the paper gives none for that study).
"""

from __future__ import annotations

from typing import Any

from tmpjump.model.design import TMPDesign
from tmpjump.model.jumper import Jumper, compression_from
from tmpjump.errors import InvalidParameterError

PRESET_NAMES: tuple[str, ...] = ("nonlinear", "linear", "baseline", "parametric-base")

# Geometry in the paper's units (mm, deg, N/rad per unit length).
_DESIGNS: dict[str, dict[str, float]] = {
    "nonlinear": dict(N=8, alpha_deg=30, c_mm=21.1, d_mm=34.2, l_mm=39.9, m_mm=23.2,
                      kM_hat=0.0186, kS_hat=0.0946),
    "linear": dict(N=8, alpha_deg=50, c_mm=34.0, d_mm=21.6, l_mm=31.7, m_mm=39.1,
                   kM_hat=0.0946, kS_hat=0.0186),
    "baseline": dict(N=8, alpha_deg=40, c_mm=30, d_mm=30, l_mm=30, m_mm=30,
                     kM_hat=0.005, kS_hat=0.005),
    "parametric-base": dict(N=8, alpha_deg=50, c_mm=30, d_mm=30, l_mm=30, m_mm=30,
                            kM_hat=0.0186, kS_hat=0.0946),
}

# Experiment: eta, masses (g) and the release compression (mm) or folding ratio.
_EXPERIMENTS: dict[str, dict[str, float]] = {
    "nonlinear": dict(eta=0.89, m1_g=17.7, m2_g=17.6, compression_mm=110.0),
    "linear": dict(eta=0.85, m1_g=17.9, m2_g=17.9, compression_mm=110.0),
    "parametric-base": dict(eta=0.89, m1_g=17.7, m2_g=17.6, folding_ratio=0.75),
}


def _check_name(name: str) -> None:
    if name not in PRESET_NAMES:
        raise InvalidParameterError("preset", name, "one of " + ", ".join(PRESET_NAMES))


def preset_design(name: str, **overrides: Any) -> TMPDesign:
    """The design of preset ``name``, with optional overrides in user units.

    Parameters
    ----------
    name : str
        One of :data:`PRESET_NAMES`.
    **overrides
        Keyword arguments of :meth:`TMPDesign.from_user_units` (``alpha_deg=45``, ``crease_law=...``).
    """
    _check_name(name)
    return TMPDesign.from_user_units(**{**_DESIGNS[name], **overrides})


def preset_experiment(name: str) -> dict[str, float]:
    """The experiment values (eta, m1_g, m2_g, compression_mm or folding_ratio) of a preset; empty for baseline."""
    _check_name(name)
    return dict(_EXPERIMENTS.get(name, {}))


def preset_jumper(name: str, design: TMPDesign | None = None, **overrides: Any) -> Jumper:
    """The jumper of preset ``name``.

    Parameters
    ----------
    name : str
        One of :data:`PRESET_NAMES`.
    design : TMPDesign, optional
        Use this design instead of the preset's.
    **overrides
        ``eta``, ``m1_g``, ``m2_g``, ``compression_mm`` or ``folding_ratio``, ``g``, ``liftoff``.
        Giving one of ``compression_mm`` / ``folding_ratio`` replaces the preset's choice.

    Raises
    ------
    InvalidParameterError
        For ``baseline`` unless eta, m1_g, m2_g and a compression are all given.

    Examples
    --------
    >>> from tmpjump import preset_jumper
    >>> jumper = preset_jumper("nonlinear")
    >>> round(jumper.F_max, 3), round(jumper.k_eq, 3), round(jumper.C, 5)   # N, N/m, N s/m
    (4.738, 43.075, 0.04318)
    """
    _check_name(name)
    values: dict[str, Any] = preset_experiment(name)
    if "compression_mm" in overrides or "folding_ratio" in overrides:
        values.pop("compression_mm", None)
        values.pop("folding_ratio", None)
    values.update({k: v for k, v in overrides.items() if v is not None})
    missing = [k for k in ("eta", "m1_g", "m2_g") if k not in values]
    if "compression_mm" not in values and "folding_ratio" not in values:
        missing.append("compression_mm or folding_ratio")
    if missing:
        raise InvalidParameterError(
            "preset", name, f"a preset with an experiment, or give {', '.join(missing)} "
            "(the paper gives no masses, eta or compression for it)")
    design = design if design is not None else preset_design(name)
    u_max = compression_from(design, compression_mm=values.pop("compression_mm", None),
                             folding_ratio=values.pop("folding_ratio", None))
    m1 = values.pop("m1_g") * 1e-3
    m2 = values.pop("m2_g") * 1e-3
    return Jumper(design=design, m1=m1, m2=m2, u_max=u_max, **values)

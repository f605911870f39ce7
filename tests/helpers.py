"""Test helpers: designs as the oracle's parameter dicts, random designs inside the paper's bounds."""

from __future__ import annotations

import math

import numpy as np

import oracle_model as om

from tmpjump.model.design import TMPDesign
from tmpjump.model.jumper import Jumper


# The user's units, converted here with constants of the test's own (not tmpjump.units), so that
# a wrong factor in the package's conversion cannot reach the oracle's side too.
_USER_FACTORS = {"_mm": 1e-3, "_deg": math.pi / 180.0, "_g": 1e-3}
_ORACLE_NAMES = {"m1_g": "m1", "m2_g": "m2", "compression_mm": "u_max"}


def si_from_user(user: dict) -> dict:
    """User-unit inputs (``c_mm``, ``alpha_deg``, ``m1_g``, ``compression_mm``, ...) as the oracle's SI keys."""
    out = {}
    for key, value in user.items():
        suffix = next((s for s in _USER_FACTORS if key.endswith(s)), None)
        if suffix is None:
            out[key] = value
        else:
            name = _ORACLE_NAMES.get(key, key[: -len(suffix)])
            out[name] = value * _USER_FACTORS[suffix]
    return out


def oracle_params(design: TMPDesign | str, jumper: Jumper | None = None, **user: object) -> dict:
    """The parameter dict of tests/oracle_model.py.

    Parameters
    ----------
    design : TMPDesign or str
        A preset's name: its values as the oracle itself converted them from MODEL.md's table
        (``oracle_model.PRESETS``), with ``user`` overrides in the user's units (``theta_M0_deg=52``,
        ``compression_mm=80``, ``m1_g=20``, ``folding_ratio=0.6``, ``crease_law="tangent"``,
        ``liftoff=...``) converted here, never by the package. Or a design the test built in SI
        itself (``random_designs``): its fields as they are.
    jumper : Jumper, optional
        With an SI design: the jumper's SI values too.
    """
    if isinstance(design, str):
        p = dict(om.PRESETS[design])
        user = dict(user)
        ratio = user.pop("folding_ratio", None)
        p.update(si_from_user(user))
        if ratio is not None:
            p["u_max"] = om.u_max_from_folding_ratio(p, float(ratio))  # type: ignore[arg-type]
        return p
    if user:
        raise TypeError("user-unit overrides go with a preset's name, not with an SI design")
    from tmpjump.model.presets import PRESET_NAMES, preset_design

    # A preset's design came through the package's user-unit conversion: its name must be given instead.
    for name in PRESET_NAMES:
        if design == preset_design(name):
            raise TypeError(f"the design of preset {name!r}: pass the name (and user-unit overrides), "
                            "so that the oracle gets the user's numbers, not the package's conversion")
    p = design.to_dict()
    if jumper is not None:
        p.update(eta=jumper.eta, m1=jumper.m1, m2=jumper.m2, u_max=jumper.u_max, g=jumper.g,
                 liftoff=jumper.liftoff)
    return p


def random_designs(count: int, seed: int, *, crease_laws=("secant", "tangent")) -> list[TMPDesign]:
    """Designs drawn uniformly inside the parametric study's bounds (Table 2) and over the options."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        out.append(TMPDesign(
            N=int(rng.integers(6, 11)),
            alpha=math.radians(rng.uniform(30, 70)),
            c=rng.uniform(0.020, 0.040), d=rng.uniform(0.020, 0.040),
            l=rng.uniform(0.020, 0.040), m=rng.uniform(0.020, 0.040),
            kM_hat=rng.choice([0.0186, 0.0946]) * rng.uniform(0.5, 2.0),
            kS_hat=rng.choice([0.0186, 0.0946]) * rng.uniform(0.5, 2.0),
            theta_M0=math.radians(rng.uniform(45, 75)),
            main_fold_coefficient=float(rng.choice([8.0, 32.0])),
            crease_law=crease_laws[i % len(crease_laws)],
        ))
    return out


def relative_error(a: float, b: float) -> float:
    """|a - b| / |b|."""
    return abs(a - b) / abs(b)


def as_at_a_terminal() -> None:
    """A subprocess's ``preexec_fn``: SIGINT as a foreground command at a terminal has it (a test run
    started in the background, ``cmd &`` in a script, ignores SIGINT, and its children inherit that)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)

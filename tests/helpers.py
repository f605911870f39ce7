"""Test helpers: designs as the oracle's parameter dicts, random designs inside the paper's bounds."""

from __future__ import annotations

import math

import numpy as np

from tmpjump.model.design import TMPDesign
from tmpjump.model.jumper import Jumper


def oracle_params(design: TMPDesign, jumper: Jumper | None = None) -> dict:
    """The parameter dict of tests/oracle_model.py for a design (and jumper)."""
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

"""The paper-reproduction report: every number of the paper the model can compute, side by side.

Computation (:func:`paper_comparison`, :func:`trend_study`) is separate from writing
(:func:`write_paper_report`). Each section is computed for every named reading of
:mod:`tmpjump.paper.readings`; nothing is tuned to agree with the paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from tmpjump.paper import published as paper
from tmpjump.model.bellow_force import force, force_parts
from tmpjump.model.kinematics import compression_for_folding_ratio
from tmpjump.model.presets import preset_design
from tmpjump.paper.readings import READINGS, Reading
from tmpjump.simulation.solver import JumpResult, release_jump
from tmpjump.studies.sweep import one_at_a_time_rows
from tmpjump.paper.trends import STUDY_VALUES, StudyRow, classify

REPRODUCED_WITHIN = 0.01
"""A paper number counts as reproduced when the model is within this relative difference."""

PROTOTYPES = ("nonlinear", "linear")


@dataclass(frozen=True)
class Row:
    """One number of the paper against the model."""

    quantity: str
    paper: float | None
    model: float
    unit: str = ""
    note: str = ""

    @property
    def relative_difference(self) -> float | None:
        """(model - paper) / paper, or None where the paper gives no number."""
        if self.paper is None or self.paper == 0:
            return None
        return (self.model - self.paper) / self.paper

    @property
    def reproduced(self) -> bool | None:
        rd = self.relative_difference
        return None if rd is None else abs(rd) <= REPRODUCED_WITHIN


@dataclass
class ReadingComparison:
    """All sections of the comparison for one reading."""

    reading: Reading
    baseline: list[Row] = field(default_factory=list)
    prototypes: list[Row] = field(default_factory=list)
    jumping: list[Row] = field(default_factory=list)
    jumps: dict[str, tuple[JumpResult, JumpResult]] = field(default_factory=dict)
    trends: dict[str, list[StudyRow]] = field(default_factory=dict)


def baseline_rows(reading: Reading) -> list[Row]:
    """Section 2: fold lengths and the main vs sub-fold share of the force, at R_F = 0.75."""
    design = preset_design("baseline").replace(**reading.overrides)
    u = compression_for_folding_ratio(design, 0.75)
    uu = np.linspace(0.0, u, 2001)
    main, sub = force_parts(design, uu)
    ratio = [float(np.trapezoid(part, uu) / (0.5 * part[-1] * u)) for part in (main, sub)]
    main_mm, sub_mm = paper.BASELINE_FOLD_LENGTHS_MM
    return [
        Row("main-fold length l + m + c", main_mm, design.main_fold_length * 1e3, "mm"),
        Row("sub-fold length d / sin(alpha)", sub_mm, design.sub_fold_length * 1e3, "mm",
            "paper prints 46.6; 30/sin 40 deg = 46.67"),
        Row("main-fold share of F at R_F = 0.75", None, float(main[-1] / (main[-1] + sub[-1])), "",
            "paper: the main folds give the larger part (> 0.5)"),
        Row("R_n of the main-fold part", None, ratio[0], "", "paper: the sub-folds are more nonlinear"),
        Row("R_n of the sub-fold part", None, ratio[1], "", "paper: the sub-folds are more nonlinear"),
    ]


def prototype_rows(reading: Reading, jumps: dict[str, tuple[JumpResult, JumpResult]]) -> list[Row]:
    """F_max, U and R_n of both prototypes at 110 mm."""
    rows: list[Row] = []
    for name in PROTOTYPES:
        tmp, _ = jumps[name]
        rows += [
            Row(f"{name}: F(110 mm)", None, tmp.F_max, "N"),
            Row(f"{name}: U(110 mm)", None, tmp.stored_energy, "J"),
            Row(f"{name}: R_n", paper.NONLINEARITY_RATIO[name], tmp.R_n, "",
                "paper: measured on the release curve"),
        ]
    f_ratio = jumps["linear"][0].F_max / jumps["nonlinear"][0].F_max
    rows.append(Row("F_max linear / F_max nonlinear", 1.0, f_ratio, "",
                    "paper: the two prototypes have the same force at 110 mm"))
    return rows


def jumping_rows(jumps: dict[str, tuple[JumpResult, JumpResult]]) -> list[Row]:
    """The analytical jumping table, the equivalent linear springs, and the nonlinear/linear gains."""
    rows: list[Row] = []
    for name in PROTOTYPES:
        tmp, lin = jumps[name]
        ref = paper.JUMP_ANALYTICAL[name]
        rows += [
            Row(f"{name}: airtime", ref.airtime, tmp.airtime, "s"),
            Row(f"{name}: clearance", ref.clearance * 1e3, tmp.clearance * 1e3, "mm"),
            Row(f"{name}: airtime, equivalent linear spring", None, lin.airtime, "s"),
            Row(f"{name}: clearance, equivalent linear spring", None, lin.clearance * 1e3, "mm"),
            Row(f"{name}: airtime TMP / linear spring", None, tmp.airtime / lin.airtime, ""),
        ]
    nl, li = jumps["nonlinear"][0], jumps["linear"][0]
    a, e = paper.JUMP_ANALYTICAL, paper.JUMP_EXPERIMENTAL
    rows += [
        Row("airtime nonlinear / linear prototype (analytical)", a["nonlinear"].airtime / a["linear"].airtime,
            nl.airtime / li.airtime, "", f"experiment: {e['nonlinear'].airtime / e['linear'].airtime:.3f}"),
        Row("clearance nonlinear / linear prototype (analytical)",
            a["nonlinear"].clearance / a["linear"].clearance, nl.clearance / li.clearance, "",
            f"experiment: {e['nonlinear'].clearance / e['linear'].clearance:.3f}"),
    ]
    return rows


def paper_comparison(reading: Reading, *, trends: bool = True,
                     trend_values: dict[str, Sequence[float]] | None = None) -> ReadingComparison:
    """Compute every section of the report for one reading."""
    out = ReadingComparison(reading)
    for name in PROTOTYPES:
        jumper = reading.jumper(name)
        out.jumps[name] = (release_jump(jumper), release_jump(jumper, linear=True))
    out.baseline = baseline_rows(reading)
    out.prototypes = prototype_rows(reading, out.jumps)
    out.jumping = jumping_rows(out.jumps)
    if trends:
        out.trends = trend_study(reading, trend_values)
    return out


def trend_study(reading: Reading, values: dict[str, Sequence[float]] | None = None) -> dict[str, list[StudyRow]]:
    """The one-at-a-time study of N, d and alpha (Section 4) for a reading, on the batch engine
    (which agrees with the reference solver to about 1e-8, tests/test_batch.py)."""
    study: dict[str, Sequence[float]] = dict(values or STUDY_VALUES)
    return {param: one_at_a_time_rows(param, vals, reading, serial=True) for param, vals in study.items()}


# The paper's statements about the study, as (parameter, metric, expected classification).
TREND_CLAIMS: tuple[tuple[str, str, str], ...] = (
    ("N", "airtime", "rises"), ("N", "clearance", "rises"),
    ("d_mm", "airtime", "rises"), ("d_mm", "clearance", "rises"),
    ("alpha_deg", "airtime", "falls"), ("alpha_deg", "clearance", "falls"),
    ("alpha_deg", "airtime_ratio", "rises"), ("alpha_deg", "clearance_ratio", "rises"),
    ("N", "airtime_ratio", "flat"), ("d_mm", "airtime_ratio", "flat"),
    ("N", "R_n", "flat"), ("alpha_deg", "R_n", "rises"), ("alpha_deg", "F_max", "falls"),
    # "the corresponding increase in the nonlinearity ratio is small" (Section 4)
    ("d_mm", "R_n", "rises"),
)


def trend_checks(trends: dict[str, list[StudyRow]]) -> list[tuple[str, str, str, str, bool]]:
    """(parameter, metric, paper, model, agrees) for each claim of :data:`TREND_CLAIMS`."""
    checks = []
    for param, metric, expected in TREND_CLAIMS:
        rows = trends.get(param)
        if not rows:
            continue
        got = classify([getattr(r, metric) for r in rows])
        checks.append((param, metric, expected, got, got == expected))
    ratios = [r.airtime_ratio for rows in trends.values() for r in rows if math.isfinite(r.airtime)]
    all_above = bool(ratios) and min(ratios) > 1.0
    checks.append(("all", "airtime_ratio", "> 1", f"min {min(ratios):.4f}" if ratios else "failed", all_above))
    return checks


# -- writing -----------------------------------------------------------------------------------
def _fmt(v: float | None, digits: int = 5) -> str:
    if v is None:
        return "–"
    return f"{v:.{digits}g}"


def _rows_table(rows: Sequence[Row]) -> str:
    lines = ["| quantity | paper | model | unit | rel. diff. | reproduced | note |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        rd = r.relative_difference
        rep = {None: "–", True: "yes", False: "**no**"}[r.reproduced]
        lines.append(f"| {r.quantity} | {_fmt(r.paper)} | {_fmt(r.model, 6)} | {r.unit} | "
                     f"{'–' if rd is None else f'{rd:+.2%}'} | {rep} | {r.note} |")
    return "\n".join(lines)


def _trend_tables(trends: dict[str, list[StudyRow]]) -> str:
    parts = []
    for param, rows in trends.items():
        lines = [f"`{param}` | airtime [s] | clearance [mm] | airtime / linear | clearance / linear | R_n | F_max [N] | failure",
                 "---|---|---|---|---|---|---|---"]
        for r in rows:
            lines.append(f"{r.value:g} | {_fmt(r.airtime)} | {_fmt(r.clearance * 1e3)} | {_fmt(r.airtime_ratio)} | "
                         f"{_fmt(r.clearance_ratio)} | {_fmt(r.R_n)} | {_fmt(r.F_max)} | {r.error}")
        parts.append("\n".join(lines))
    return "\n\n".join(parts)


def _figures(cmp: ReadingComparison, out_dir: Path) -> list[Path]:
    from tmpjump.report.plotting import force_curve_figure, jump_figure

    key = cmp.reading.key
    curves = []
    for name in PROTOTYPES:
        jumper = cmp.reading.jumper(name)
        u = np.linspace(0.0, jumper.u_max, 400)
        curves.append((name, u, force(jumper.design, u)))
    figs = [baseline_figure(cmp.reading, out_dir / f"baseline_{key}.png"),
            force_curve_figure(curves, out_dir / f"force_curves_{key}.png",
                               title=f"Prototypes at 110 mm, reading '{key}'")]
    for name in PROTOTYPES:
        tmp, lin = cmp.jumps[name]
        figs.append(jump_figure(tmp, out_dir / f"jump_{name}_{key}.png", linear=lin,
                                title=f"{name} prototype, reading '{key}'"))
    return figs


def baseline_figure(reading: Reading, path: Path) -> Path:
    """Fig. 2c: the baseline's force, its main- and sub-fold parts, with and without the stiffening."""
    from tmpjump.report.plotting import parts_figure

    design = preset_design("baseline").replace(**reading.overrides)
    # theta_1 and theta_2 at their bounds (1 deg, 89 deg) switch the sec^2 stiffening off over the
    # plotted range (theta_M from 22.5 deg at R_F = 0.75 to 77 deg at 0.8 of full stretch).
    plain = design.replace(theta_1=math.radians(1.0), theta_2=math.radians(89.0))
    u = np.linspace(0.8 * design.full_stretch_compression, compression_for_folding_ratio(design, 0.75), 400)
    main, sub = force_parts(design, u)
    return parts_figure(u, {"total": main + sub, "main folds": main, "sub-folds": sub,
                            "total, without stiffening": force(plain, u)}, path,
                        title=f"Section 2 baseline, reading '{reading.key}'")


def render_markdown(comparisons: Sequence[ReadingComparison], figures: dict[str, list[Path]]) -> str:
    """The report as Markdown (figures referenced by file name)."""
    out = [
        "# tmpjump: reproduction of Sadeghi et al., *Exploiting the Nonlinear Stiffness of TMP Origami "
        "Folding to Enhance Robotic Jumping Performance*",
        "",
        "Every number of the paper the model can compute, against the model of MODEL.md, for the printed "
        "model (the defaults) and the named alternative readings. 'Reproduced' means within "
        f"{REPRODUCED_WITHIN:.0%} relative. Nothing is tuned: each reading is a set of model options "
        "applied to the paper's parameters. Generated by `tmpjump report paper`.",
        "",
        "## Summary",
        "",
        _summary(comparisons),
    ]
    for cmp in comparisons:
        r = cmp.reading
        out += ["", f"## Reading `{r.key}`: {r.label}", "",
                "### Section 2 baseline (N = 8, alpha = 40 deg, c = d = l = m = 30 mm, kM_hat = kS_hat = 0.005 N/rad)",
                "", _rows_table(cmp.baseline), "",
                "### Prototypes at 110 mm (Table 1)", "", _rows_table(cmp.prototypes), "",
                "### Jumping table, analytical (Table 3), and the equivalent linear springs", "",
                _rows_table(cmp.jumping), ""]
        if cmp.trends:
            out += ["### Parametric study (Section 4, parametric-base at R_F = 0.75)", "",
                    "| parameter | metric | paper | model | agrees |", "|---|---|---|---|---|"]
            for param, metric, expected, got, ok in trend_checks(cmp.trends):
                out.append(f"| {param} | {metric} | {expected} | {got} | {'yes' if ok else '**no**'} |")
            out += ["", f"('flat': spread below {100 * 0.01:.0f} % of the mean.)", "", _trend_tables(cmp.trends), ""]
        for fig in figures.get(r.key, []):
            out.append(f"![{fig.stem}]({fig.name})")
        out.append("")
    exp = paper.JUMP_EXPERIMENTAL
    out += ["## The experiment (Table 3), for reference", "",
            "| prototype | airtime [s] | clearance [mm] |", "|---|---|---|"]
    for name in PROTOTYPES:
        m = exp[name]
        out.append(f"| {name} | {m.airtime} ± {m.airtime_sd} | {m.clearance * 1e3:.1f} ± {m.clearance_sd * 1e3:.1f} |")
    out.append("")
    return "\n".join(out)


def _summary(comparisons: Sequence[ReadingComparison]) -> str:
    lines = ["| reading | nonlinear airtime [s] | nonlinear clearance [mm] | linear airtime [s] | "
             "linear clearance [mm] | R_n nonlinear / linear | F_max linear / nonlinear |",
             "|---|---|---|---|---|---|---|"]
    a = paper.JUMP_ANALYTICAL
    lines.append(f"| paper (analytical) | {a['nonlinear'].airtime} | {a['nonlinear'].clearance * 1e3:.1f} | "
                 f"{a['linear'].airtime} | {a['linear'].clearance * 1e3:.1f} | 1.12 / 1.02 | 1 |")
    for cmp in comparisons:
        nl, li = cmp.jumps["nonlinear"][0], cmp.jumps["linear"][0]
        lines.append(f"| {cmp.reading.key} | {nl.airtime:.4f} | {nl.clearance * 1e3:.1f} | {li.airtime:.4f} | "
                     f"{li.clearance * 1e3:.1f} | {nl.R_n:.3f} / {li.R_n:.3f} | {li.F_max / nl.F_max:.3f} |")
    lines += ["", "What is not reproduced (more than "
              f"{REPRODUCED_WITHIN:.0%} off), by reading:", ""]
    for cmp in comparisons:
        missed = [r for r in cmp.prototypes + cmp.jumping + cmp.baseline if r.reproduced is False]
        failed = [c for c in trend_checks(cmp.trends) if not c[4]] if cmp.trends else []
        items = [f"{r.quantity} ({_fmt(r.model)} vs {_fmt(r.paper)} {r.unit}, {r.relative_difference:+.1%})"
                 for r in missed]
        items += [f"trend of {c[1]} with {c[0]} ({c[3]}, paper: {c[2]})" for c in failed]
        lines.append(f"- `{cmp.reading.key}`: " + ("; ".join(items) if items else "everything computed is reproduced"))
    return "\n".join(lines)


def write_paper_report(out_dir: str | Path, *, readings: Sequence[Reading] = READINGS, trends: bool = True,
                       trend_values: dict[str, Sequence[float]] | None = None) -> Path:
    """Compute and write ``paper_report.md`` with its figures into ``out_dir``; returns the Markdown path."""
    comparisons = [paper_comparison(r, trends=trends, trend_values=trend_values) for r in readings]
    return write_comparisons(comparisons, out_dir)


def write_comparisons(comparisons: Sequence[ReadingComparison], out_dir: str | Path) -> Path:
    """Write computed comparisons as ``paper_report.md`` plus figures (the file appears whole or not at all)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = {c.reading.key: _figures(c, out_dir) for c in comparisons}
    path = out_dir / "paper_report.md"
    tmp = path.with_suffix(".md.part")
    tmp.write_text(render_markdown(comparisons, figures), encoding="utf-8")
    tmp.replace(path)
    return path


def headline() -> str:
    """A few lines of headline results (printed model): both prototypes against the paper."""
    lines = ["tmpjump headline (printed model, reference solver):"]
    for name in PROTOTYPES:
        jumper = READINGS[0].jumper(name)
        tmp, lin = release_jump(jumper), release_jump(jumper, linear=True)
        ref = paper.JUMP_ANALYTICAL[name]
        lines.append(
            f"  {name:9s}: airtime {tmp.airtime:.4f} s (paper {ref.airtime}), clearance {tmp.clearance * 1e3:.1f} mm "
            f"(paper {ref.clearance * 1e3:.1f}); equivalent linear spring {lin.airtime:.4f} s / "
            f"{lin.clearance * 1e3:.1f} mm; R_n {tmp.R_n:.3f}")
    return "\n".join(lines)

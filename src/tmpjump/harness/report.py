"""The whole validation run: every check on every FMU, the figures, the Markdown report and
the JSON summary (``tmpjump validate``).

The exit status of ``tmpjump validate`` is the number of failed checks, like ``fmpy validate``.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, TypeVar

# Imported before any FMU is loaded: a pythonfmu FMU puts its resources (with a copy of tmpjump)
# on sys.path, and nothing should be imported from there.
from tmpjump.harness import cosim, figures, linear, reference, static
from tmpjump.harness.checks import Check, failed, not_measured
from tmpjump.harness.fmus import FMUInfo, open_fmus
from tmpjump.harness.massfmu import build_mass_fmu

D = TypeVar("D")

REPORT_NAME = "report.md"
SUMMARY_NAME = "summary.json"


def default_report_dir() -> Path:
    """``build/validation/`` in the source checkout."""
    from tmpjump.paths import output_root

    return output_root() / "build" / "validation"


@dataclass
class Section:
    """One part of the report: a title, its check rows, its figures (paths relative to the report)."""

    title: str
    checks: list[Check] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


@dataclass
class Summary:
    """The result of a validation run."""

    out_dir: Path
    sections: list[Section] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def checks(self) -> list[Check]:
        return [c for s in self.sections for c in s.checks]

    @property
    def failed(self) -> int:
        return len(failed(self.checks))

    @property
    def report(self) -> Path:
        return self.out_dir / REPORT_NAME

    def to_dict(self) -> dict[str, Any]:
        checks = self.checks
        return {
            "passed": len(checks) - self.failed,
            "failed": self.failed,
            "checks": [c.to_dict() for c in checks],
            "report": str(self.report),
            "figures": [str(self.out_dir / f) for s in self.sections for f in s.figures],
            "seconds": round(self.seconds, 1),
        }

    def text(self) -> str:
        """A short console summary: the failed rows, then the totals."""
        lines = [f"FAIL  {c.subject}: {c.name} = {_fmt(c.measured)} {c.unit} (limit {c.relation} "
                 f"{_fmt(c.threshold)}) {c.detail[:160]}" for c in failed(self.checks)]
        n = len(self.checks)
        lines.append(f"{n - self.failed} of {n} checks passed, {self.failed} failed "
                     f"(validation took {self.seconds:.0f} s); report: {self.report}")
        return "\n".join(lines)


def _fmt(x: float) -> str:
    return "n/a" if not math.isfinite(float(x)) else f"{float(x):.4g}"


_clock_origin = [time.time()]
"""The time the progress lines count from: the start of the run (or of the command that started it)."""


def _progress(message: str) -> None:
    sys.stderr.write(f"[validate {time.time() - _clock_origin[0]:6.0f} s] {message}\n")
    sys.stderr.flush()


# -- per FMU -----------------------------------------------------------------------------------------
def _guarded(info: FMUInfo, stage: str, run: Callable[[], tuple[list[Check], D]], no_data: D) -> tuple[list[Check], D]:
    """``run()`` (checks, data), or, if it raises, a failed row naming the exception and ``no_data``:
    an FMU that breaks a stage in an unforeseen way (a NaN start value, a crafted file) fails that
    stage, and the other stages and FMUs are still validated."""
    try:
        return run()
    except Exception as exc:  # noqa: BLE001 - any failure of an FMU under test is a finding
        text = " ".join(f"{type(exc).__name__}: {exc}".split())
        return not_measured(info.label, stage, [f"{stage} checks ran"], 0, f"the {stage} checks stopped: {text}"), no_data


def validate_one(info: FMUInfo, fig_dir: Path, quick: bool) -> Section:
    """Static, reference and linear checks of one FMU, with its figures."""

    section = Section(f"{info.label} ({info.model}, FMI {info.description.fmiVersion}, "
                      f"{' + '.join(info.interfaces)})")
    name = figures.slug(info.label)
    _progress(f"{info.label}: static checks")
    section.checks += _guarded(info, "static", lambda: (static.static_checks(info), None), None)[0]
    _progress(f"{info.label}: against the reference solver")
    no_comparisons: list[Any] = []
    checks, data = _guarded(info, "reference", lambda: reference.validate_reference(info), no_comparisons)
    section.checks += checks
    if info.model == "TMPJumper":
        for preset in sorted({c.run.preset for c in data}):
            cmps = [c for c in data if c.run.preset == preset]
            section.figures.append(figures.jump_figure(info.label, preset, cmps, fig_dir / f"{name}_{preset}_jump.png"))
    elif data:
        section.figures.append(figures.force_grid_figure(info.label, data, fig_dir / f"{name}_force_grid.png"))
    _progress(f"{info.label}: linear models")
    no_linear_data: dict[str, Any] = {}
    checks, lin = _guarded(info, "linear", lambda: linear.validate_linear(info, quick=quick), no_linear_data)
    section.checks += checks
    signals = lin.get("small_signal", [])
    for mode in ("ground", "flight"):
        sigs = [s for s in signals if s.mode == mode]
        if sigs:
            section.figures.append(figures.bode_figure(info.label, sigs, fig_dir / f"{name}_{mode}_bode.png"))
            section.figures.append(figures.response_figure(info.label, sigs[0],
                                                           fig_dir / f"{name}_{mode}_response.png"))
    sweeps = [s for s in signals if s.sweep]
    if sweeps:
        section.figures.append(figures.amplitude_figure(info.label, sweeps, fig_dir / f"{name}_amplitude.png"))
    return section


# -- the system-level co-simulation ------------------------------------------------------------------
def _cosim_candidates(infos: Iterable[FMUInfo], model: str) -> list[FMUInfo]:
    """The FMI 2 CS FMUs of ``model`` (libcosim imports FMI 2), the native ones first (fast)."""
    found = [i for i in infos if i.model == model and i.fmi_major == 2 and "CS" in i.interfaces]
    return sorted(found, key=lambda i: (not i.label.startswith("fmi2/"), i.label))


def cosim_section(infos: list[FMUInfo], out_dir: Path, fig_dir: Path, quick: bool) -> Section:
    section = Section("System-level co-simulation (libcosimpy and fmpy)")
    springs, jumpers = _cosim_candidates(infos, "TMPSpringDamper"), _cosim_candidates(infos, "TMPJumper")
    if not springs and not jumpers:
        section.notes.append("No FMI 2 Co-Simulation TMPSpringDamper or TMPJumper among the FMUs: skipped.")
        return section
    if springs:
        spring = springs[0]
        _progress(f"co-simulation: building TMPMass, convergence study with {spring.label}")
        try:
            mass: Path | None = build_mass_fmu(out_dir / "fmus")
        except Exception as exc:  # noqa: BLE001 - no compiler is a finding
            section.checks += not_measured("cosim", cosim.GROUP, ["TMPMass FMU built"], 0, str(exc))
            mass = None
        if mass is not None:
            steps = cosim.QUICK_STEPS if quick else cosim.STEPS
            studies = cosim.convergence_study(spring, mass, steps)
            for study in studies:
                section.checks += cosim.convergence_checks(f"cosim {spring.label}", study)
            section.figures.append(figures.convergence_figure(
                f"{spring.label} between two TMPMass FMUs", studies, fig_dir / "cosim_convergence.png"))
            section.notes.append(
                f"Release jump of the nonlinear preset: {spring.label} between two TMPMass FMUs (exact "
                "point masses, the lower one with ground contact), in libcosim (fixed step) and in a "
                "Gauss-Seidel fmpy master loop, against tmpjump's monolithic reference solver.")
            if not quick:  # the other springs (pythonfmu: ~2.5 ms per step) as drop-in replacements
                for other in springs[1:]:
                    _progress(f"co-simulation: {other.label} in place of {spring.label}")
                    section.checks += cosim.drop_in_checks(other, spring, mass, studies[0].runs[0])
            _progress("co-simulation: repeated-jump demo (three FMUs)")
            demo = cosim.demo_system(spring, mass)
            section.checks += cosim.demo_checks(f"cosim {spring.label}", demo, first_only=True)
            section.figures.append(figures.demo_figure(demo, fig_dir / "cosim_demo_system.png"))
    for jumper in jumpers:
        _progress(f"co-simulation: repeated-jump demo ({jumper.label})")
        demo = cosim.demo_jumper(jumper)
        section.checks += cosim.demo_checks(f"cosim {jumper.label}", demo)
        section.figures.append(figures.demo_figure(demo, fig_dir / f"cosim_demo_{figures.slug(jumper.label)}.png"))
    if jumpers:
        section.notes.append(
            "Repeated jumps: an actuator (a 200 Hz digital controller, force sampled and held) ramps "
            "F_ext up to hold the bellow at u_max, holds, releases at once and rests, three times; "
            "libcosim's override manipulator drives the FMU's input.")
    return section


# -- the whole run -----------------------------------------------------------------------------------
def run_validation(paths: list[Path], out_dir: Path, quick: bool = False, cosim: bool = True,
                   clock_origin: float | None = None) -> Summary:
    """Validate every FMU in ``paths``; write ``out_dir/report.md``, ``summary.json`` and the figures.

    The progress lines on stderr count seconds from ``clock_origin`` (a :func:`time.time`; default
    the start of this run), so that a command running several stages shows one clock; the
    summary's seconds are this run's own.
    """
    start = time.time()
    _clock_origin[0] = start if clock_origin is None else clock_origin
    out_dir = Path(out_dir)
    fig_dir = out_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    summary = Summary(out_dir)
    infos, problems = open_fmus(paths)
    try:
        for path, reason in problems:
            summary.sections.append(Section(str(path), not_measured(str(path), "static", ["readable FMU of ours"],
                                                                    0, reason)))
        slave_modules: dict[str, str] = {}
        for info in infos:
            clash = _pythonfmu_clash(info, slave_modules)
            summary.sections.append(clash if clash is not None else validate_one(info, fig_dir, quick))
        if cosim:
            summary.sections.append(cosim_section(infos, out_dir, fig_dir, quick))
    finally:
        for info in infos:
            info.cleanup()
    summary.seconds = time.time() - start
    write_report(summary, quick)
    (out_dir / SUMMARY_NAME).write_text(json.dumps(_clean(summary.to_dict()), indent=2) + "\n")
    return summary


def _pythonfmu_clash(info: FMUInfo, seen: dict[str, str]) -> Section | None:
    """A failed section if a pythonfmu FMU's slave module was already loaded by another FMU.

    pythonfmu imports the slave by its module name into the importing process; a second FMU with
    the same module name would silently run the first one's code, so it is not validated here.
    """
    marker = info.unzipdir / "resources" / "slavemodule.txt"
    if not marker.is_file():
        return None
    module = marker.read_text().strip()
    if module not in seen:
        seen[module] = info.label
        return None
    reason = (f"pythonfmu slave module {module!r} was already loaded from {seen[module]}: in one process "
              "this FMU would run that code; validate it in a run of its own")
    return Section(f"{info.label} (not validated)", not_measured(info.label, "static", ["pythonfmu slave module "
                                                                                      "not yet loaded"], 0, reason))


def _clean(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_clean(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_report(summary: Summary, quick: bool) -> Path:
    """The Markdown report: totals, one table per FMU (and the co-simulation), the figures."""
    checks = summary.checks
    lines = ["# FMU validation report", "",
             f"{len(checks) - summary.failed} of {len(checks)} checks passed, **{summary.failed} failed** "
             f"({summary.seconds:.0f} s{', quick set' if quick else ''}). A check passes when its measured "
             "value is within its threshold; a value that could not be measured fails (n/a).", "",
             "| section | checks | failed |", "|---|---|---|"]
    for s in summary.sections:
        lines.append(f"| {s.title} | {len(s.checks)} | {len(failed(s.checks))} |")
    for s in summary.sections:
        lines += ["", f"## {s.title}", ""]
        lines += [n + "\n" for n in s.notes]
        if s.checks:
            lines += ["| verdict | group | check | measured | limit | unit | detail |", "|---|---|---|---|---|---|---|"]
            for c in s.checks:
                detail = c.detail.replace("|", "/")
                lines.append(f"| {'PASS' if c.passed else '**FAIL**'} | {c.group} | {c.name} | {_fmt(c.measured)} | "
                             f"{c.relation} {_fmt(c.threshold)} | {c.unit} | {detail} |")
        for f in s.figures:
            rel = Path(f).relative_to(summary.out_dir)
            lines += ["", f"![{rel.stem}]({rel.as_posix()})"]
    summary.report.write_text("\n".join(lines) + "\n")
    return summary.report

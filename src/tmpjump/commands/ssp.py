"""``tmpjump ssp``: the jumper system (TMPSpringDamper between two point masses with ground contact)
as an SSP 1.0 archive, with the parameter sets of the paper's two prototypes."""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from tmpjump.commands.output_files import check_output_file
from tmpjump.errors import TMPJumpError
from tmpjump.paths import output_root

MAX_EXPERIMENT_STEPS = 10_000_000
"""Most communication steps of the archive's default experiment (an importer that runs it pays
one step each: a step of 1e-320 s would never end)."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("ssp", help="write the jumper system as an SSP archive (FMUs, .ssd, .ssv presets)",
                       description="Write an SSP 1.0 archive of the harness's jumper system: the native "
                                   "FMI 2 TMPSpringDamper between two TMPMass point masses (the lower with "
                                   "ground contact), SystemStructure.ssd with components, connectors, "
                                   "connections and units, and the parameter sets of the nonlinear (default) "
                                   "and linear prototypes as .ssv files. The FMUs are built fresh. The archive "
                                   "is checked against the SSP 1.0 schemas before it is kept.")
    p.add_argument("--out", type=Path, default=None, help="archive to write (default build/ssp/TMPJumperSystem.ssp)")
    p.add_argument("--step", type=float, default=None,
                   help="communication step of the default experiment, s (default 6.25e-5)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from tmpjump.fmi.native_fmus import build_fmu
    from tmpjump.harness.massfmu import build_mass_fmu
    from tmpjump.harness.ssp import DEFAULT_STEP, STOP_TIME, validate_ssp, write_system_ssp

    step = DEFAULT_STEP if args.step is None else args.step
    smallest = STOP_TIME / MAX_EXPERIMENT_STEPS
    if not (step >= smallest and step < 1.0):
        raise TMPJumpError(f"invalid --step {step!r} s: allowed {smallest:g} s <= step < 1 s (at most "
                           f"{MAX_EXPERIMENT_STEPS:,} steps to the experiment's stop time {STOP_TIME:g} s)")
    out = args.out if args.out is not None else output_root() / "build" / "ssp" / "TMPJumperSystem.ssp"
    if out.suffix != ".ssp":
        raise TMPJumpError(f"invalid --out {str(out)!r}: an SSP archive's name ends in .ssp")
    check_output_file(out, "--out")
    with tempfile.TemporaryDirectory(prefix="tmpjump_ssp_") as tmp:
        work = Path(tmp)
        spring = build_fmu("TMPSpringDamper", 2, work / "fmus", work / "gen")
        mass = build_mass_fmu(work)
        written = write_system_ssp(out, spring, mass, step)
    problems = validate_ssp(written)
    if problems:
        written.unlink()
        raise TMPJumpError(f"the SSP archive does not validate against the SSP 1.0 schemas: {problems[0]}")
    print(written)
    return 0

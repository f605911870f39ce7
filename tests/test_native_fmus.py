"""The native C FMUs (FMI 2.0 and FMI 3.0, ME + CS) as black boxes: build, validators, accuracy.

Expected values come from outside the FMUs: the reference solver
(:func:`tmpjump.simulation.solver.release_jump`, :func:`tmpjump.simulation.solver.simulate`), the MODEL.md presets and
ARCHITECTURE.md's interface. The FMUs are run by importers we did not write: fmpy (CVode for Model
Exchange, its co-simulation master), libcosimpy (libcosim) and fmpy's CMake build of the shipped
sources.
"""

from __future__ import annotations

import math

import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from tmpjump.model.dynamics import JumperSystem
from tmpjump.simulation.history import StepSequence
from tmpjump.model.presets import preset_design, preset_jumper
from tmpjump.simulation.solver import release_jump, simulate

KEYS = ("fmi2/TMPSpringDamper", "fmi2/TMPJumper", "fmi3/TMPSpringDamper", "fmi3/TMPJumper")
PLATFORM = {"fmi2": "linux64", "fmi3": "x86_64-linux"}
PARAMETERS = ("N", "alpha", "c", "d", "l", "m", "kM_hat", "kS_hat", "theta_M0", "theta_1", "theta_2",
              "main_fold_coefficient", "crease_law", "eta", "m1", "m2", "u_max")
SD_OUTPUTS = ("F", "F_spring", "F_damper", "theta_M", "folding_ratio", "energy")
JUMPER_OUTPUTS = ("y1", "v1", "y2", "v2", "u", "F_spring", "F_damper", "R_ground", "airborne", "airtime",
                  "clearance", "t_liftoff", "t_landing", "jumps", "launch_airtime", "launch_clearance",
                  "launch_t_liftoff", "launch_t_landing", "best_airtime", "best_clearance")
OUT = ["airtime", "clearance", "t_liftoff", "t_landing", "jumps", "airborne", "y1", "v1", "R_ground"]


def preset_starts(preset: str) -> dict[str, float]:
    """Start values of a preset for the jumper FMU (the FMU's own starts are the nonlinear preset)."""
    values = preset_jumper(preset).to_dict()
    starts = {k: values[k] for k in PARAMETERS if k != "crease_law"}
    starts["u0"] = values["u_max"]
    return starts


def first_flight(result: np.ndarray) -> dict[str, float]:
    """Airtime and clearance of the first flight from a sampled run of the jumper.

    The airtime and landing time are those of the first sample with a non-zero ``airtime`` (the
    first landing: at a coarse step the next hop may already have begun there); clearance and
    lift-off time those of the last sample with ``jumps == 1`` (after the apex, in flight or on the
    ground before the next hop).
    """
    landed = np.flatnonzero(result["airtime"] > 0)
    assert landed.size, "no landing in the simulated interval"
    i = landed[0]
    last = np.flatnonzero(result["jumps"] == 1)[-1]
    return dict(airtime=float(result["airtime"][i]), clearance=float(result["clearance"][last]),
                t_liftoff=float(result["t_liftoff"][last]), t_landing=float(result["t_landing"][i]))


def run_release(fmu: Path, preset: str, fmi_type: str, step: float, stop: float) -> np.ndarray:
    return simulate_fmu(str(fmu), fmi_type=fmi_type, start_values=preset_starts(preset), stop_time=stop,
                        output_interval=step, step_size=step if fmi_type == "CoSimulation" else None, output=OUT)


# ---- build artefacts and validators -----------------------------------------------------------------

@pytest.mark.parametrize("key", KEYS)
def test_fmu_carries_binary_and_sources(native_fmus, key) -> None:
    path = native_fmus[key]
    fmi, model = key.split("/")
    assert path.name == f"{model}.fmu" and path.parent.name == fmi
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
    assert f"binaries/{PLATFORM[fmi]}/{model}.so" in names
    md = read_model_description(str(path))
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == model
    (config,) = md.buildConfigurations  # FMI 2: <SourceFiles>; FMI 3: sources/buildDescription.xml
    listed = config.sourceFileSets[0].sourceFiles
    assert listed and all(f"sources/{f}" in names for f in listed)
    assert f"sources/{model}_variables.h" in names
    if fmi == "fmi3":
        assert "sources/buildDescription.xml" in names


@pytest.mark.parametrize("key", KEYS)
def test_binary_exports_only_the_fmi_api_and_needs_no_libgcc(native_fmus, key, tmp_path) -> None:
    fmi, model = key.split("/")
    with zipfile.ZipFile(native_fmus[key]) as zf:
        binary = Path(zf.extract(f"binaries/{PLATFORM[fmi]}/{model}.so", tmp_path))
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True,
                             check=True).stdout.split()
    functions = [s for s in symbols[2::3]]
    assert functions and all(name.startswith(fmi) for name in functions), functions
    needed = subprocess.run(["readelf", "-d", str(binary)], capture_output=True, text=True, check=True).stdout
    assert "libgcc_s" not in needed


@pytest.mark.parametrize("key", KEYS)
def test_fmpy_validator_finds_no_problem(native_fmus, key) -> None:
    assert validate_fmu(str(native_fmus[key])) == []


@pytest.mark.parametrize("key", KEYS)
def test_fmutool_check_is_clean(native_fmus, key) -> None:
    result = subprocess.run(["fmutool", "-input", str(native_fmus[key]), "-check"], capture_output=True, text=True)
    out = result.stdout + result.stderr
    assert result.returncode == 0, out
    assert "ERROR" not in out, out
    assert f"compliant with FMI-{key[3]}.0" in out and "No semantic error" in out, out


@pytest.mark.parametrize("fmi", ["fmi2", "fmi3"])
def test_interface_follows_the_architecture(native_fmus, fmi) -> None:
    jumper_values = preset_jumper("nonlinear").to_dict()
    for model, inputs, outputs in (("TMPSpringDamper", {"u", "u_dot"}, set(SD_OUTPUTS)),
                                   ("TMPJumper", {"F_ext"}, set(JUMPER_OUTPUTS))):
        md = read_model_description(str(native_fmus[f"{fmi}/{model}"]))
        by_name = {v.name: v for v in md.modelVariables}
        assert {v.name for v in md.modelVariables if v.causality == "input"} == inputs
        assert {v.name for v in md.modelVariables if v.causality == "output"} == outputs
        assert {v.name for v in md.modelVariables if v.causality == "calculatedParameter"} == {"H0", "k_eq", "C"}
        params = {v.name for v in md.modelVariables if v.causality == "parameter"}
        assert set(PARAMETERS) <= params
        assert by_name["crease_law"].type == "Enumeration"
        assert [item.name for item in by_name["crease_law"].declaredType.items] == ["secant", "tangent"]
        for name in PARAMETERS:
            if name != "crease_law":  # start values = the nonlinear preset
                assert float(by_name[name].start) == pytest.approx(jumper_values[name], rel=1e-15)
        assert by_name["alpha"].unit == "rad" and by_name["alpha"].displayUnit == "deg"
        assert by_name["d"].unit == "m" and by_name["d"].displayUnit == "mm"
        assert by_name["m1"].unit == "kg" and by_name["m1"].displayUnit == "g"
        # min/max: the physical bounds (MODEL.md "Limits"; 1 deg keeps the unit cell from degenerating)
        assert float(by_name["eta"].max) == 1.0 and float(by_name["alpha"].min) == pytest.approx(math.radians(1))
        assert float(by_name["m1"].min) == 1e-4 and float(by_name["m1"].max) == 100.0
        if model == "TMPJumper":
            assert md.numberOfContinuousStates == 4 and md.numberOfEventIndicators == 5
            assert [d.variable.derivative.name for d in md.derivatives] == ["y1", "v1", "y2", "v2"]
            assert by_name["airborne"].type == "Boolean" and by_name["jumps"].type in ("Integer", "Int32")
            assert float(by_name["u0"].start) == pytest.approx(jumper_values["u_max"])


def test_a_missing_compiler_is_a_clear_error(monkeypatch, tmp_path) -> None:
    from tmpjump.errors import TMPJumpError
    from tmpjump.native import physics_library as builder

    # the host's physics library is compiled by $CC (the FMU binaries by zig: test_native_platforms.py)
    monkeypatch.setenv("CC", "no-such-compiler-tmpjump")
    with pytest.raises(TMPJumpError, match="needs a C compiler: 'no-such-compiler-tmpjump' was not found"):
        builder.build_physics_library(tmp_path)
    assert not any(tmp_path.iterdir())


def test_code_generation_is_deterministic() -> None:
    from tmpjump.fmi import native_codegen as cg

    for model in ("TMPSpringDamper", "TMPJumper"):
        a, b = cg.model_table(model), cg.model_table(model)
        assert cg.model_description_fmi2(a) == cg.model_description_fmi2(b)
        assert cg.model_description_fmi3(a) == cg.model_description_fmi3(b)
        assert cg.variables_header(a) == cg.variables_header(b)
        assert a.token == b.token


@pytest.mark.parametrize("fmi", ["fmi2", "fmi3"])
def test_shipped_sources_rebuild_with_fmpy(native_fmus, native_jump_references, fmi, tmp_path) -> None:
    from fmpy.build import build_platform_binary

    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed")  # fmpy's build needs it (pip install cmake)
    unzipped = Path(extract(str(native_fmus[f"{fmi}/TMPJumper"]), str(tmp_path / "fmu")))
    binary = unzipped / "binaries" / PLATFORM[fmi] / "TMPJumper.so"
    binary.unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(unzipped, build_dir=tmp_path / "build")
    assert binary.is_file()
    result = simulate_fmu(str(unzipped), fmi_type="CoSimulation", stop_time=0.65, output_interval=0.01,
                          step_size=0.01, output=OUT)
    flight = first_flight(result)
    ref = native_jump_references["nonlinear"]
    assert flight["airtime"] == pytest.approx(ref.airtime, rel=1e-6)
    assert flight["clearance"] == pytest.approx(ref.clearance, rel=1e-6)


# ---- accuracy: Model Exchange with CVode, Co-Simulation at three step sizes ---------------------------

@pytest.mark.parametrize("fmi", ["fmi2", "fmi3"])
@pytest.mark.parametrize("preset", ["nonlinear", "linear"])
def test_model_exchange_cvode_release_jump_matches_reference(native_fmus, native_jump_references, fmi,
                                                              preset) -> None:
    ref = native_jump_references[preset]
    # CVode (fmpy's ME solver) with the FMU's DefaultExperiment tolerance, 1e-10
    result = run_release(native_fmus[f"{fmi}/TMPJumper"], preset, "ModelExchange", 1e-3, ref.t_landing + 0.01)
    flight = first_flight(result)
    assert flight["airtime"] == pytest.approx(ref.airtime, rel=1e-6)
    assert flight["clearance"] == pytest.approx(ref.clearance, rel=1e-6)
    assert flight["t_liftoff"] == pytest.approx(ref.t_liftoff, rel=1e-6)


@pytest.mark.parametrize("fmi", ["fmi2", "fmi3"])
@pytest.mark.parametrize("preset", ["nonlinear", "linear"])
@pytest.mark.parametrize("step", [1e-3, 1e-2, 5e-2])
def test_co_simulation_release_jump_matches_reference_at_any_step(native_fmus, native_jump_references, fmi,
                                                                  preset, step) -> None:
    ref = native_jump_references[preset]
    stop = np.ceil((ref.t_landing + 1e-3) / step) * step
    result = run_release(native_fmus[f"{fmi}/TMPJumper"], preset, "CoSimulation", step, stop)
    flight = first_flight(result)
    assert flight["airtime"] == pytest.approx(ref.airtime, rel=1e-6)
    assert flight["clearance"] == pytest.approx(ref.clearance, rel=1e-6)
    assert flight["t_liftoff"] == pytest.approx(ref.t_liftoff, rel=1e-6)
    assert flight["t_landing"] == pytest.approx(ref.t_landing, rel=1e-6)


@pytest.mark.parametrize("option, start, jumper", [
    ("tangent crease law", {"crease_law": 1},
     lambda: preset_jumper("nonlinear", design=preset_design("nonlinear", crease_law="tangent"))),
    ("spring-only lift-off", {"liftoff": 1}, lambda: preset_jumper("nonlinear", liftoff="spring-only")),
])
def test_model_options_set_through_their_enumerations(native_fmus, option, start, jumper) -> None:
    ref = release_jump(jumper())
    for key, fmi_type, step in (("fmi3/TMPJumper", "ModelExchange", 1e-3), ("fmi2/TMPJumper", "CoSimulation", 1e-2)):
        result = simulate_fmu(str(native_fmus[key]), fmi_type=fmi_type, start_values=start, output=OUT,
                              stop_time=np.ceil((ref.t_landing + 1e-3) / step) * step, output_interval=step)
        flight = first_flight(result)
        assert flight["airtime"] == pytest.approx(ref.airtime, rel=1e-6), (option, key)
        assert flight["clearance"] == pytest.approx(ref.clearance, rel=1e-6), (option, key)


@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
def test_landing_is_followed_by_the_ground_phase(native_fmus, native_jump_references, fmi_type) -> None:
    ref = native_jump_references["nonlinear"]
    result = run_release(native_fmus["fmi2/TMPJumper"], "nonlinear", fmi_type, 1e-3, 0.65)
    t = result["time"]
    ground = (t > ref.t_landing + 1e-3) & (result["jumps"] == 1)
    assert np.count_nonzero(ground) > 20  # the reference hops again at 0.6576 s
    assert not result["airborne"][ground].any()
    assert np.all(result["y1"][ground] == 0.0) and np.all(result["v1"][ground] == 0.0)
    assert np.all(result["R_ground"][ground] > 0.0)
    # fmpy records the state at a located root before the event update: just past the surface
    assert np.all(result["y1"] >= -1e-12)
    assert np.all(result["R_ground"][result["airborne"].astype(bool)] == 0.0)


def test_repeated_jumps_under_an_external_force_history(native_fmus, tmp_path) -> None:
    """Compress with F_ext = 4 N, release, land, hop, compress again: every flight as the reference."""
    jumper = preset_jumper("nonlinear")
    u0, step, t_end = 0.02, 5e-3, 3.0
    history = StepSequence(times=(0.0, 0.6, 1.6, 2.2), values=(4.0, 0.0, 4.0, 0.0))  # on the step grid
    reference = simulate(JumperSystem(jumper), history, t_end=t_end,
                         initial_state=np.array([0.0, 0.0, jumper.H0 - u0, 0.0]))
    md = read_model_description(str(native_fmus["fmi2/TMPJumper"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(native_fmus["fmi2/TMPJumper"]), str(tmp_path / "fmu"))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="TMPJumper", instanceName="cycles")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["u0"]], [u0])
    fmu.exitInitializationMode()
    liftoffs, landings = {}, set()
    for n in range(int(round(t_end / step))):
        t = n * step
        fmu.setReal([vr["F_ext"]], [history(t)])
        fmu.doStep(t, step)
        t_lo, t_la = fmu.getReal([vr["t_liftoff"], vr["t_landing"]])
        (jumps,) = fmu.getInteger([vr["jumps"]])
        if jumps:
            liftoffs[jumps] = t_lo
        if t_la > 0:
            landings.add(t_la)  # every flight lasts longer than a step: each landing is seen
    fmu.terminate()
    fmu.freeInstance()
    assert len(liftoffs) == len(reference.flights) >= 5
    np.testing.assert_allclose([liftoffs[k] for k in sorted(liftoffs)],
                               [f.t_liftoff for f in reference.flights], rtol=0, atol=1e-6)
    np.testing.assert_allclose(sorted(landings), [f.t_landing for f in reference.flights if f.t_landing],
                               rtol=0, atol=1e-6)


# ---- an importer we did not write: libcosim ---------------------------------------------------------------

def test_libcosim_runs_the_fmi2_co_simulation_fmus(native_fmus, native_jump_references) -> None:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    from tmpjump.model.bellow_force import force

    # libcosim (its FMI Library) ignores Enumeration variables: crease_law keeps its start value,
    # "secant", which both presets use.
    log_output_level(CosimLogLevel.ERROR)
    step_ns = 10_000_000
    execution = CosimExecution.from_step_size(step_size=step_ns)
    jumpers = {preset: execution.add_local_slave(local_slave=CosimLocalSlave(
        fmu_path=str(native_fmus["fmi2/TMPJumper"]), instance_name=f"jumper_{preset}"))
        for preset in ("nonlinear", "linear")}
    spring = execution.add_local_slave(local_slave=CosimLocalSlave(
        fmu_path=str(native_fmus["fmi2/TMPSpringDamper"]), instance_name="spring"))
    refs = {i: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
            for i in (*jumpers.values(), spring)}
    for name, value in preset_starts("linear").items():
        index = jumpers["linear"]
        setter = execution.integer_initial_value if name == "N" else execution.real_initial_value
        assert setter(index, refs[index][name], value)
    assert execution.real_initial_value(spring, refs[spring]["u"], 0.05)
    assert execution.real_initial_value(spring, refs[spring]["u_dot"], 0.2)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    # stop between the first landing and the next hop (nonlinear 0.6085/0.6576 s, linear 0.9594/0.9926 s)
    for preset, stop in (("nonlinear", 0.63), ("linear", 0.97)):
        assert execution.simulate_until(target_time=int(round(stop * 1e9 / step_ns)) * step_ns)
        index = jumpers[preset]
        airtime, clearance = observer.last_real_values(index, [refs[index]["airtime"], refs[index]["clearance"]])
        (jumps,) = observer.last_integer_values(index, [refs[index]["jumps"]])
        ref = native_jump_references[preset]
        assert jumps == 1
        assert airtime == pytest.approx(ref.airtime, rel=1e-6)
        assert clearance == pytest.approx(ref.clearance, rel=1e-6)
    F, F_damper = observer.last_real_values(spring, [refs[spring]["F"], refs[spring]["F_damper"]])
    design = preset_jumper("nonlinear")
    assert F_damper == pytest.approx(design.C * 0.2, rel=1e-14)
    assert F == pytest.approx(float(force(design.design, 0.05)) + design.C * 0.2, rel=1e-14)

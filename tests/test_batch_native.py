"""The C batch engine (BatchOptions(engine="c")) against the reference solver and the NumPy engine;
the default engine ("auto"); which physics library loads (prebuilt, cache, from source)."""

from __future__ import annotations

import ctypes
import logging
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from tmpjump import preset_jumper, release_jump
from tmpjump.cli import main
from tmpjump.native import physics_library as physics
from tmpjump.native import platforms
from tmpjump.simulation import batch, batch_native
from tmpjump.simulation.batch import BatchOptions, evaluate_jumpers, resolve_engine, resolve_options
from tmpjump.simulation.batch_native import native_engine, physics_library
from tmpjump.model.jumper import Jumper
from tmpjump.model.presets import preset_design
from tmpjump.errors import FoldLimitError, InvalidParameterError, TMPJumpError
from tmpjump.studies.sweep import StudyBase, random_points, study_bounds

from helpers import random_designs, relative_error
from test_native_fmu_behaviour import me_jumper, unzipped  # noqa: F401 (unzipped: the FMUs' fixture)


@pytest.fixture(scope="module")
def jumpers() -> list[Jumper]:
    designs = random_designs(6, seed=31)
    out = [Jumper.from_folding_ratio(d, 0.72, eta=0.89, m1=0.0177, m2=0.0176) for d in designs]
    # a landing that starts the next flight at once, and the paper's lift-off criterion
    out.append(preset_jumper("nonlinear", design=preset_jumper("nonlinear").design.replace(main_fold_coefficient=8)))
    out.append(preset_jumper("linear", liftoff="spring-only"))
    return out


def test_c_engine_matches_the_reference_solver(jumpers) -> None:
    got = evaluate_jumpers(jumpers, BatchOptions(engine="c"))
    for i, jumper in enumerate(jumpers):
        for linear, runs in ((False, got.tmp), (True, got.linear)):
            try:
                ref = release_jump(jumper, linear=linear)
            except FoldLimitError as exc:  # a design of the sample stretches flat: the same in C
                assert "full stretch" in runs.error[i], runs.error[i]
                t_c = float(re.search(r"t = ([0-9.eE+-]+) s", runs.error[i]).group(1))
                assert abs(t_c - exc.time) < 1e-6 * exc.time
                continue
            assert runs.error[i] == "", runs.error[i]
            assert relative_error(runs.airtime[i], ref.airtime) < 1e-6, (i, linear)
            assert relative_error(runs.clearance[i], ref.clearance) < 1e-6, (i, linear)
            assert relative_error(runs.t_liftoff[i], ref.t_liftoff) < 1e-6, (i, linear)


def test_c_and_numpy_engines_agree(jumpers) -> None:
    c = evaluate_jumpers(jumpers, BatchOptions(engine="c"))
    numpy = evaluate_jumpers(jumpers, BatchOptions(engine="numpy"))
    assert [bool(e) for e in c.tmp.error] == [bool(e) for e in numpy.tmp.error]
    for name in ("airtime", "clearance"):
        for a, b, failed in zip(getattr(c.tmp, name), getattr(numpy.tmp, name), c.tmp.error):
            assert failed or relative_error(a, b) < 1e-6
    assert list(c.R_n) == list(numpy.R_n)  # the same Python physics fills the static metrics


def test_c_engine_failures_are_rows_with_their_reason() -> None:
    good = preset_jumper("nonlinear")
    stretched = preset_jumper("linear", eta=1.0)  # full stretch at t = 0.0205 s (test_solver.py)
    got = evaluate_jumpers([good, stretched, good], BatchOptions(engine="c"))
    assert got.error[0] == got.error[2] == ""
    assert "fold limit" in got.tmp.error[1] or "stretch" in got.tmp.error[1]
    assert got.tmp.airtime[1] != got.tmp.airtime[1]  # NaN where it failed
    assert relative_error(got.tmp.airtime[0], release_jump(good).airtime) < 1e-6


def test_unknown_engine_is_rejected() -> None:
    with pytest.raises(InvalidParameterError, match="engine"):
        BatchOptions(engine="fortran")


# -- the default engine ("auto"), the two engines' agreement, and which library loads ---------------

# Each engine's airtime and clearance are within 3e-8 relative of a tight reference at the batch
# defaults (BatchOptions' docstring, tests/test_batch_accuracy.py), so the two are within twice that.
ENGINES_AGREE = 2 * 3e-8
FAILURE_KINDS = ("fold limit", "no lift-off", "did not land")


def _kind(error: str) -> str:
    """The kind of a failed jump's reason (the two engines word their messages differently)."""
    return next((k for k in FAILURE_KINDS if k in error), error)


def _fold_time(error: str) -> float:
    return float(re.search(r"at t = ([0-9.eE+-]+) s", error).group(1))


def _ending_early() -> list[Jumper]:
    """Jumps that end before landing: full stretch mid-flight, full stretch on the way up, no lift-off."""
    return [preset_jumper("linear", eta=1.0),
            preset_jumper("parametric-base", design=preset_design("parametric-base", theta_M0_deg=84.0)),
            preset_jumper("nonlinear", compression_mm=2.0, m1_g=200.0)]


@pytest.mark.parametrize("t_end", [10.0, 0.45])  # 0.45 s: the longer flights of the sample have not landed
def test_the_engines_agree_on_random_designs_within_their_accuracy(t_end) -> None:
    base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("folding_ratio", 0.75))
    sample = [base.jumper(p) for p in random_points(study_bounds(), 40, seed=29)]
    sample = sample + [j.replace(design=j.design.replace(crease_law="tangent"), liftoff="spring-only")
                       for j in sample[:10]] + _ending_early()
    options = dict(t_end=t_end)
    c = evaluate_jumpers(sample, BatchOptions(engine="c", **options))
    numpy = evaluate_jumpers(sample, BatchOptions(engine="numpy", **options))
    compared = failed = 0
    for runs_c, runs_numpy in ((c.tmp, numpy.tmp), (c.linear, numpy.linear)):
        for i in range(len(sample)):
            e_c, e_numpy = runs_c.error[i], runs_numpy.error[i]
            assert _kind(e_c) == _kind(e_numpy), (i, e_c, e_numpy)
            if e_c:
                failed += 1
                assert math.isnan(runs_c.airtime[i]) and math.isnan(runs_numpy.airtime[i])
                if _kind(e_c) == "fold limit":  # the numpy message rounds the time to 6 digits
                    assert relative_error(_fold_time(e_c), _fold_time(e_numpy)) < 1e-5, (e_c, e_numpy)
                continue
            for name in ("airtime", "clearance", "t_liftoff", "t_landing"):
                a, b = getattr(runs_c, name)[i], getattr(runs_numpy, name)[i]
                assert relative_error(a, b) < ENGINES_AGREE, (i, name, a, b)
            compared += 1
    assert compared >= (40 if t_end > 1 else 10) and failed >= 3, (compared, failed)  # the sample has both kinds
    if t_end < 1:
        assert any("did not land" in e for e in c.tmp.error)


def test_auto_is_the_c_engine_where_its_library_loads() -> None:
    assert not isinstance(native_engine(), str), native_engine()  # the package's own library loads here
    assert resolve_engine("auto") == "c" and BatchOptions().engine == "auto"
    jumpers = [preset_jumper("nonlinear"), preset_jumper("linear")]
    default = evaluate_jumpers(jumpers)
    c = evaluate_jumpers(jumpers, BatchOptions(engine="c"))
    assert list(default.tmp.airtime) == list(c.tmp.airtime) and list(default.linear.steps) == list(c.linear.steps)


def test_auto_falls_back_to_numpy_with_a_one_line_note(monkeypatch, caplog) -> None:
    reason = "the C physics library is not available: no zig build for x86_64-linux (zig missing)"
    monkeypatch.setattr(batch, "native_engine", lambda: reason)
    monkeypatch.setattr(batch, "_noted", [])
    jumpers = [preset_jumper("nonlinear")]
    with caplog.at_level(logging.WARNING, logger="tmpjump"):
        got = evaluate_jumpers(jumpers)
        evaluate_jumpers(jumpers)
    notes = [r.getMessage() for r in caplog.records if r.name == "tmpjump"]
    assert len(notes) == 1 and "\n" not in notes[0] and reason in notes[0] and "NumPy" in notes[0], notes
    numpy = evaluate_jumpers(jumpers, BatchOptions(engine="numpy"))
    assert list(got.tmp.airtime) == list(numpy.tmp.airtime)
    assert resolve_options(BatchOptions()).engine == "numpy"


def test_engine_c_where_no_library_loads_is_an_error_with_the_reason(monkeypatch) -> None:
    monkeypatch.setattr(batch_native, "native_engine", lambda: "the C physics library is not available: why")
    with pytest.raises(TMPJumpError, match="not available: why"):
        evaluate_jumpers([preset_jumper("nonlinear")], BatchOptions(engine="c"))


def test_version_names_the_loaded_library(capsys) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("tmpjump ") and lines[1].startswith("batch engine (auto): c; C physics library")
    assert str(native_engine().path) in lines[1]


# -- the prebuilt library: chosen first, only when it matches the sources -------------------------

@pytest.fixture(scope="module")
def host_build(tmp_path_factory) -> Path:
    """The zig build of this machine's library (build_prebuilt: the wheel's build hook), made once."""
    return physics.build_prebuilt(platforms.host_platform(), tmp_path_factory.mktemp("prebuilt"))


@pytest.fixture
def prebuilt(tmp_path, monkeypatch, host_build) -> Path:
    """The package's prebuilt folder holding ``host_build`` (a copy), and an empty cache; returns the library."""
    folder = tmp_path / "lib" / host_build.parent.name
    shutil.copytree(host_build.parent, folder)
    monkeypatch.setattr(physics, "PREBUILT_DIR", tmp_path / "lib")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return folder / host_build.name


def _no_compilers(monkeypatch) -> None:
    monkeypatch.setenv("ZIG", "no-such-zig")
    monkeypatch.setenv("CC", "no-such-cc")


def test_a_prebuilt_library_is_loaded_first_and_needs_no_compiler(prebuilt, monkeypatch) -> None:
    _no_compilers(monkeypatch)
    found = physics.find_physics_library()
    assert (found.origin, found.path, found.platform) == ("prebuilt", prebuilt, platforms.host_platform().name)
    assert "prebuilt, shipped with the package" in found.describe()
    assert found.lib.tmp_param_names().decode().split(",")[0] == "N"


def test_a_prebuilt_library_of_other_sources_is_not_loaded(prebuilt, monkeypatch, tmp_path) -> None:
    stamp = prebuilt.parent / physics.STAMP_NAME
    stamp.write_text(stamp.read_text().replace(physics.source_digest()[:12], "000000000000"))
    found = physics.find_physics_library()  # the same zig build, made in the (empty) cache instead
    assert found.origin == "cache" and physics.cache_dir() in found.path.parents
    assert found.path.read_bytes() == prebuilt.read_bytes()  # reproducible: the same bytes as the prebuilt one
    _no_compilers(monkeypatch)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "other-cache"))
    with pytest.raises(TMPJumpError) as error:
        physics.find_physics_library()
    text = str(error.value)
    assert "other C sources" in text and "no zig build" in text and "no build from source" in text, text


def test_the_engines_library_computes_what_the_fmus_compute_bit_for_bit(unzipped) -> None:
    """The C engine's library (the zig build of the FMUs' sources and flags) and the native FMUs give
    the same derivatives to the bit, at random states of both contact modes."""
    lib = physics_library()
    names = lib.tmp_param_names().decode().split(",")
    rng = np.random.default_rng(29)
    for key in ("fmi2/TMPJumper", "fmi3/TMPJumper"):
        inst = me_jumper(unzipped, key)
        p = np.array([float(v) for v in inst.get(*names)])
        H0 = inst.get("H0")[0]
        for _ in range(8):
            x = np.array([0.0, 0.0, H0 - rng.uniform(1e-3, 8e-3), rng.normal(0.0, 2.0)])
            inst.set_states(x)
            dx, A, B, z = np.empty(4), np.empty(16), np.empty(4), np.empty(5)
            message = ctypes.create_string_buffer(300)
            pointers = [a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in (p, x, dx, A, B, z)]
            assert lib.tmp_jumper_field(pointers[0], 0, 0.0, pointers[1], *pointers[2:], message, 300) == 0
            assert list(inst.derivatives()) == list(dx), key
        inst.free()


def test_the_c_engine_reports_progress_by_block_and_threads_give_the_same_numbers() -> None:
    base = StudyBase.from_jumper(preset_jumper("parametric-base"), ("folding_ratio", 0.75))
    jumpers = [base.jumper(p) for p in random_points(study_bounds(), 2 * batch_native.BLOCK_ROWS + 7, seed=3)]
    ticks: list[float] = []
    one = evaluate_jumpers(jumpers, BatchOptions(engine="c"), progress=ticks.append)
    assert len(ticks) == 2 * 3 and sum(ticks) == len(jumpers)  # three blocks, TMP and linear jump, half a design each
    threaded = []
    two = evaluate_jumpers(jumpers, BatchOptions(engine="c", threads=2), progress=threaded.append)
    assert sorted(threaded) == sorted(ticks)
    for which in ("tmp", "linear"):
        for name in ("airtime", "clearance", "t_liftoff", "t_landing", "steps"):
            np.testing.assert_array_equal(getattr(getattr(two, which), name), getattr(getattr(one, which), name))
    assert two.error == one.error

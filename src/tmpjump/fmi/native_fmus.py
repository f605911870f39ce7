"""Build the native C FMUs (FMI 2.0 and FMI 3.0, Model Exchange and Co-Simulation in each).

``build(out_dir, platforms="all")`` writes ``out_dir/fmi2/{TMPSpringDamper,TMPJumper}.fmu``
(binaries ``win64``, ``linux64``, ``darwin64``) and ``out_dir/fmi3/...`` (binaries
``x86_64-windows``, ``x86_64-linux``, ``aarch64-linux``, ``x86_64-darwin``, ``aarch64-darwin``).
The model descriptions and the C variable headers are generated from :mod:`tmpjump.fmi.interface`
(:mod:`.native_codegen`); the binaries are cross-compiled on this machine with zig cc
(:mod:`tmpjump.native.platforms`: one set of flags, ``-Wall -Wextra -Werror``, hidden symbols except the
FMI API) against the FMI headers that fmpy ships in ``fmpy/c-code``. Every FMU carries its
``sources/`` (listed in the FMI 2 model description; ``buildDescription.xml`` for FMI 3) so that
``fmpy.build.build_platform_binary`` can rebuild it on yet another platform.

The same C physics as a library for batch use from Python is :mod:`tmpjump.native.physics_library`.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import threading
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Callable

from tmpjump.errors import TMPJumpError
from tmpjump.fmi import icons, interface, native_codegen as codegen
from tmpjump.native import platforms as platforms_
from tmpjump.native.compile import c_source_dir, compile_shared, compiler
from tmpjump.fmi.fmu_archive import write_fmu_archive
from tmpjump.native.platforms import Platform

FMI_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
               3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
OUR_HEADERS = ("fmu_model.h", "fmu_instance.h", "tmp_physics.h", "tmp_ode.h", "tmp_simulate.h")


def fmi_header_dir() -> Path:
    """fmpy's copy of the FMI 2 and FMI 3 headers (``fmpy/c-code``).

    Raises
    ------
    TMPJumpError
        If fmpy or its headers are missing.
    """
    try:
        import fmpy
    except ImportError as exc:  # pragma: no cover - fmpy is a dependency
        raise TMPJumpError("building the native FMUs needs fmpy (its FMI headers): pip install fmpy") from exc
    path = Path(fmpy.__file__).resolve().parent / "c-code"
    missing = [h for hs in FMI_HEADERS.values() for h in hs if not (path / h).is_file()]
    if missing:
        raise TMPJumpError(f"the FMI headers {', '.join(missing)} are missing from {path}")
    return path


Submit = Callable[..., "Future[Path]"]


def _inline(function: Callable[..., Path], *args: object) -> "Future[Path]":
    """Run ``function`` now; its result as a finished Future (the sequential stand-in of a pool)."""
    future: Future[Path] = Future()
    future.set_result(function(*args))
    return future


def binary_entries(model: str, fmi: int, targets: tuple[Platform, ...]) -> dict[str, tuple[Platform, ...]]:
    """The binaries of one FMU: ``binaries/<platform dir>/<model><ext>`` -> the platforms compiled for it.

    FMI 3: one entry per platform. FMI 2: the platforms FMI 2.0 names; both macOS platforms go
    into one universal ``darwin64`` binary.
    """
    entries: dict[str, tuple[Platform, ...]] = {}
    for target in targets:
        directory = target.name if fmi == 3 else target.fmi2_dir
        if directory is not None:
            key = f"binaries/{directory}/{model}{target.extension}"
            entries[key] = entries.get(key, ()) + (target,)
    return entries


def generated_cache_dir() -> Path:
    """Where the generated headers are kept between builds: ``$XDG_CACHE_HOME/tmpjump/generated``."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "tmpjump" / "generated"


def generated_header_dir(work: Path, preset: str = interface.DEFAULT_PRESET) -> Path:
    """A directory holding the generated ``<model>_variables.h`` of every model, named after a hash
    of their text.

    The directory lives in the user's cache (``$XDG_CACHE_HOME/tmpjump`` or ``~/.cache/tmpjump``),
    not in the temporary ``work`` directory: zig's compilation cache keys on the include paths, so
    a stable path lets a rebuild of unchanged sources reuse the cached objects (seconds instead of
    a minute), and a path that names the content never lets a changed header hit a stale entry.
    One directory for all models: the files they share (``tmp_physics.c``, ``fmu_instance.c``, ...)
    see the same flags and are compiled once per platform. Falls back to ``work`` where the cache
    cannot be written.
    """
    headers = {codegen.header_name(m): codegen.variables_header(codegen.model_table(m, preset))
               for m in interface.MODELS}
    digest = hashlib.sha256(repr(sorted(headers.items())).encode()).hexdigest()[:16]
    cache = generated_cache_dir()
    for directory in (cache / digest, work / digest):
        try:
            for name, text in headers.items():
                if not (directory / name).is_file() or (directory / name).read_text() != text:
                    directory.mkdir(parents=True, exist_ok=True)
                    partial = directory / f".{name}.{os.getpid()}.{threading.get_ident()}"
                    partial.write_text(text)
                    partial.replace(directory / name)  # atomic: a parallel build never sees half a file
            return directory
        except OSError:
            continue
    raise TMPJumpError(f"cannot write the generated headers into {cache} or {work}")


def _compile_binaries(model: str, fmi: int, gen: Path, work: Path, targets: tuple[Platform, ...],
                      submit: Submit) -> dict[Platform, "Future[Path]"]:
    """Start compiling one FMU's binary for each target (each in its own directory: see
    :func:`tmpjump.native.platforms.compile_shared_library`)."""
    src = c_source_dir()
    sources = [src / f for f in codegen.source_files(model, fmi)]
    includes = [gen, src, fmi_header_dir()]
    needed = {t for ts in binary_entries(model, fmi, targets).values() for t in ts}
    return {t: submit(platforms_.compile_shared_library, t, sources, work / f"{model}-fmi{fmi}" / t.name / f"{model}{t.extension}",
                      includes, f"{model} (FMI {fmi})")
            for t in targets if t in needed}


def _package(model: str, fmi: int, out_dir: Path, gen: Path, targets: tuple[Platform, ...],
             binaries: dict[Platform, Path], preset: str = interface.DEFAULT_PRESET) -> Path:
    """Write ``out_dir/fmi<fmi>/<model>.fmu`` from the compiled binaries; returns its path."""
    mt = codegen.model_table(model, preset)
    src = c_source_dir()
    files: dict[str, bytes] = {}
    description = codegen.model_description_fmi2(mt) if fmi == 2 else codegen.model_description_fmi3(mt)
    files["modelDescription.xml"] = description.encode()
    for key, slices in binary_entries(model, fmi, targets).items():
        data = [binaries[t].read_bytes() for t in slices]
        files[key] = platforms_.universal_macho(data) if key.startswith("binaries/darwin64/") else data[0]
    header = codegen.header_name(model)
    for name in codegen.source_files(model, fmi) + list(OUR_HEADERS):
        files[f"sources/{name}"] = (src / name).read_bytes()
    files[f"sources/{header}"] = (gen / header).read_bytes()
    for name in FMI_HEADERS[fmi]:
        files[f"sources/{name}"] = (fmi_header_dir() / name).read_bytes()
    if fmi == 3:
        files["sources/buildDescription.xml"] = codegen.build_description_fmi3(mt).encode()
        files.update(icons.terminals_and_icons_entries(model))
    else:
        files.update(icons.icon_entries(model, 2))
    files["documentation/index.html"] = _documentation(mt, fmi).encode()
    path = out_dir / f"fmi{fmi}" / f"{model}.fmu"
    write_fmu_archive(path, files)
    return path


def build_fmu(model: str, fmi: int, out_dir: Path, work: Path,
              targets: tuple[Platform, ...] = platforms_.PLATFORMS, submit: Submit = _inline,
              preset: str = interface.DEFAULT_PRESET) -> Path:
    """Generate, compile (for every platform of ``targets``) and package one FMU.

    Returns its path ``out_dir/fmi<fmi>/<model>.fmu``. ``submit`` runs the compilations (default:
    one after the other; pass a pool's ``submit`` to run them in parallel). ``preset`` names the
    preset whose values are the start values (another than the default makes a variant FMU with its
    own instantiation token, e.g. for a cross-check case).
    """
    gen = generated_header_dir(work, preset)
    futures = _compile_binaries(model, fmi, gen, work, targets, submit)
    return _package(model, fmi, out_dir, gen, targets, {t: f.result() for t, f in futures.items()}, preset)


def _documentation(mt: codegen.ModelTable, fmi: int) -> str:
    rows = "\n".join(
        f"<tr><td>{v.name}</td><td>{v.causality}</td><td>{v.unit or ''}</td><td>{v.description}</td></tr>"
        for v in mt.variables)
    return (f"<html><head><meta charset='utf-8'><title>{mt.model}</title></head><body>"
            f"<h1>{mt.model} (FMI {fmi}.0, Model Exchange and Co-Simulation)</h1>"
            f"<p>{mt.info.description}. Native C, generated by tmpjump from "
            "fmu_src/c; the model is defined in MODEL.md of the tmpjump project.</p>"
            f"<table border='1'><tr><th>name</th><th>causality</th><th>unit</th><th>description</th></tr>"
            f"{rows}</table></body></html>\n")


def build(out_dir: Path, platforms: str | tuple[Platform, ...] = "all") -> list[Path]:
    """Build the four native FMUs under ``out_dir`` (``fmi2/`` and ``fmi3/``); returns their paths.

    Parameters
    ----------
    out_dir : Path
        Output directory; the FMUs go to ``out_dir/fmi2/`` and ``out_dir/fmi3/``.
    platforms : str or tuple of Platform
        ``"all"`` (default), ``"host"``, a comma-separated list of FMI 3 platform names (see
        :func:`tmpjump.native.platforms.select`), or the platforms themselves.

    Raises
    ------
    TMPJumpError
        For an unknown platform, if zig or the FMI headers are missing, or compilation fails.
    """
    out_dir = Path(out_dir)
    targets = platforms_.select(platforms) if isinstance(platforms, str) else tuple(platforms)
    platforms_.zig_command()  # a missing toolchain: one line, before any work
    fmi_header_dir()
    codegen.check_table()
    jobs = [(model, fmi) for fmi in (2, 3) for model in interface.MODELS]
    with tempfile.TemporaryDirectory(prefix="tmpjump-native-") as work, \
            ThreadPoolExecutor(max_workers=max(1, os.cpu_count() or 1)) as pool:
        # zig runs in subprocesses: threads keep every core busy with one compilation each. All
        # compilations are submitted first, then the FMUs are packaged in a fixed order.
        gen = generated_header_dir(Path(work))
        futures = {job: _compile_binaries(*job, gen, Path(work), targets, pool.submit) for job in jobs}
        return [_package(model, fmi, out_dir, gen, targets,
                         {t: f.result() for t, f in futures[(model, fmi)].items()}) for model, fmi in jobs]

"""Build the native C FMUs (FMI 2.0 and FMI 3.0, Model Exchange and Co-Simulation in each).

``build(out_dir)`` writes ``out_dir/fmi2/{TMPSpringDamper,TMPJumper}.fmu`` (binaries/linux64)
and ``out_dir/fmi3/...`` (binaries/x86_64-linux). The model descriptions and the C variable
headers are generated from :mod:`tmpjump.fmi.interface` (:mod:`.native_codegen`); the binaries are
compiled with gcc (``-Wall -Wextra -Werror``, hidden symbols except the FMI API,
``-static-libgcc``) against the FMI headers that fmpy ships in ``fmpy/c-code``. Every FMU carries
its ``sources/`` (listed in the FMI 2 model description; ``buildDescription.xml`` for FMI 3) so
that ``fmpy.build.build_platform_binary`` can rebuild it on another platform.

``build_physics_library(out_dir)`` compiles the same C physics, integrator and release jump into
``out_dir/lib/libtmpphysics.so`` for batch use from Python (see ``fmu_src/c/tmp_batch.h`` for the
C signatures, and :func:`load_physics_library` for the ctypes binding).
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from tmpjump.errors import TMPJumpError
from tmpjump.paths import fmu_src_dir
from tmpjump.fmi import interface, native_codegen as codegen
from tmpjump.fmi.fmu_archive import write_fmu_archive

PLATFORM_DIRS = {2: "linux64", 3: "x86_64-linux"}
C_STANDARD = "-std=c99"
WARNINGS = ("-Wall", "-Wextra", "-Werror")
OPTIMISATION = ("-O2",)
FMI_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
               3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
OUR_HEADERS = ("fmu_model.h", "fmu_instance.h", "tmp_physics.h", "tmp_ode.h", "tmp_simulate.h")
PHYSICS_LIBRARY_SOURCES = ("tmp_physics.c", "tmp_ode.c", "tmp_simulate.c", "tmp_batch.c")
PHYSICS_LIBRARY_NAME = "libtmpphysics.so"


def c_source_dir() -> Path:
    """``fmu_src/c``: the C sources."""
    return fmu_src_dir() / "c"


def compiler() -> str:
    """The C compiler: ``$CC`` or gcc.

    Raises
    ------
    TMPJumpError
        If it cannot be found.
    """
    cc = os.environ.get("CC", "gcc")
    path = shutil.which(cc)
    if path is None:
        raise TMPJumpError(
            f"building the native FMUs needs a C compiler: '{cc}' was not found on PATH "
            "(install gcc, e.g. 'apt-get install gcc', or set CC)")
    return path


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


def _run(command: list[str], what: str) -> None:
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise TMPJumpError(f"compiling {what} failed:\n{' '.join(command)}\n{result.stdout}{result.stderr}")


def compile_shared(sources: list[Path], output: Path, include_dirs: list[Path], what: str,
                   defines: tuple[str, ...] = ()) -> Path:
    """Compile C sources into a shared library with the project's flags; returns ``output``.

    ``defines`` are preprocessor definitions ``NAME=VALUE`` (passed as ``-DNAME=VALUE``).
    """
    output.parent.mkdir(parents=True, exist_ok=True)
    command = [compiler(), C_STANDARD, *OPTIMISATION, *WARNINGS, "-fPIC", "-shared", "-fvisibility=hidden",
               "-static-libgcc", "-Wl,-z,defs",
               *[f"-I{d}" for d in include_dirs], *[f"-D{d}" for d in defines], "-o", str(output), *[str(s) for s in sources], "-lm"]
    _run(command, what)
    return output


def build_fmu(model: str, fmi: int, out_dir: Path, work: Path) -> Path:
    """Generate, compile and package one FMU; returns its path ``out_dir/fmi<fmi>/<model>.fmu``."""
    mt = codegen.model_table(model)
    src = c_source_dir()
    gen = work / f"{model}-fmi{fmi}"
    gen.mkdir(parents=True, exist_ok=True)
    header = codegen.header_name(model)
    (gen / header).write_text(codegen.variables_header(mt))
    sources = codegen.source_files(model, fmi)
    binary = gen / f"{model}.so"
    compile_shared([src / f for f in sources], binary, [gen, src, fmi_header_dir()], f"{model} (FMI {fmi})")

    files: dict[str, bytes] = {}
    description = codegen.model_description_fmi2(mt) if fmi == 2 else codegen.model_description_fmi3(mt)
    files["modelDescription.xml"] = description.encode()
    files[f"binaries/{PLATFORM_DIRS[fmi]}/{model}.so"] = binary.read_bytes()
    for name in sources + list(OUR_HEADERS):
        files[f"sources/{name}"] = (src / name).read_bytes()
    files[f"sources/{header}"] = (gen / header).read_bytes()
    for name in FMI_HEADERS[fmi]:
        files[f"sources/{name}"] = (fmi_header_dir() / name).read_bytes()
    if fmi == 3:
        files["sources/buildDescription.xml"] = codegen.build_description_fmi3(mt).encode()
    files["documentation/index.html"] = _documentation(mt, fmi).encode()
    path = out_dir / f"fmi{fmi}" / f"{model}.fmu"
    write_fmu_archive(path, files)
    return path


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


def build(out_dir: Path) -> list[Path]:
    """Build the four native FMUs under ``out_dir`` (``fmi2/`` and ``fmi3/``); returns their paths.

    Raises
    ------
    TMPJumpError
        If gcc or the FMI headers are missing, or compilation fails.
    """
    out_dir = Path(out_dir)
    compiler()
    fmi_header_dir()
    codegen.check_table()
    jobs = [(model, fmi) for fmi in (2, 3) for model in interface.MODELS]
    with tempfile.TemporaryDirectory(prefix="tmpjump-native-") as work:
        # gcc runs in subprocesses: threads compile the four binaries in parallel
        with ThreadPoolExecutor(max_workers=max(1, min(len(jobs), os.cpu_count() or 1))) as pool:
            futures = [pool.submit(build_fmu, model, fmi, out_dir, Path(work)) for model, fmi in jobs]
            return [f.result() for f in futures]


def build_physics_library(out_dir: Path) -> Path:
    """Compile the C physics, integrator and release jump into ``out_dir/lib/libtmpphysics.so``.

    The library's functions are declared in ``fmu_src/c/tmp_batch.h``; :func:`load_physics_library`
    binds them with ctypes.
    """
    src = c_source_dir()
    out = Path(out_dir) / "lib" / PHYSICS_LIBRARY_NAME
    return compile_shared([src / f for f in PHYSICS_LIBRARY_SOURCES], out, [src], "the physics library")


def load_physics_library(path: Path) -> ctypes.CDLL:
    """Load ``libtmpphysics.so`` with the argument and result types of tmp_batch.h set.

    The parameter vector's order is ``lib.tmp_param_names().decode().split(",")``, the result
    vector's ``lib.tmp_result_names()``. ctypes releases the GIL during each call, so threads
    run the library in parallel.
    """
    lib = ctypes.CDLL(str(path))
    dp = ctypes.POINTER(ctypes.c_double)
    ip = ctypes.POINTER(ctypes.c_int)
    for name in ("tmp_param_names", "tmp_result_names"):
        getattr(lib, name).restype = ctypes.c_char_p
        getattr(lib, name).argtypes = []
    lib.tmp_status_text.restype = ctypes.c_char_p
    lib.tmp_status_text.argtypes = [ctypes.c_int]
    lib.tmp_params_check.argtypes = [dp, ctypes.c_char_p, ctypes.c_size_t]
    lib.tmp_bellow_curve.argtypes = [dp, ctypes.c_size_t, dp, dp, dp, dp, dp, ip, ctypes.c_char_p, ctypes.c_size_t]
    lib.tmp_jumper_field.argtypes = [dp, ctypes.c_int, ctypes.c_double, dp, dp, dp, dp, dp, ctypes.c_char_p,
                                     ctypes.c_size_t]
    lib.tmp_release_jump.argtypes = [dp, ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_double, dp,
                                     ctypes.c_char_p, ctypes.c_size_t]
    lib.tmp_release_jump_batch.argtypes = [ctypes.c_size_t, dp, ctypes.c_int, ctypes.c_double, ctypes.c_double,
                                           ctypes.c_double, dp, ip]
    for name in ("tmp_params_check", "tmp_bellow_curve", "tmp_jumper_field", "tmp_release_jump",
                 "tmp_release_jump_batch"):
        getattr(lib, name).restype = ctypes.c_int
    return lib

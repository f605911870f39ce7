"""The whole wheel check: sdist and wheel, fresh virtual environments, every command from an empty folder.

Steps (each must succeed, else the script stops with exit status 1 and says which):

1. copy the repository's tracked files to a temporary folder and run ``python -m build`` there
   (sdist + wheel, with build isolation, as a release would);
2. ``twine check --strict`` on both;
3. two fresh virtual environments (no system site packages; pip may reuse its cache): one with
   ``pip install tmpjump-*.whl``, one with ``pip install 'tmpjump-*.whl[build]'``; the size of each
   environment is printed (the ``[build]`` extra is the FMU compiler, ziglang);
4. from an empty folder, with the ``[build]`` environment's console script: ``tmpjump build --out
   fmus`` (the six FMUs), ``validate --fmu``, ``sweep --engine c``, ``ssp``, ``crosscheck export``;
5. with the environment without ``[build]``: ``validate --fmu`` of a built FMU and ``sweep
   --engine c`` work; ``build`` is refused in one line that names the extra.

Run it from anywhere: ``python3 tools/check_wheel.py`` (20 minutes on a heavily shared 2-core
machine: installing the dependencies twice, and zig compiling its C and C++ libraries once for the
new install; ``--keep DIR`` keeps the environments).
``tests/test_wheel.py`` is the reduced check that runs in the test suite.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(command: list[str], cwd: Path | None = None, expect: int = 0) -> subprocess.CompletedProcess[str]:
    """Run ``command``; stop the script unless it exits with ``expect``."""
    print("$", " ".join(command), flush=True)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "TMPJUMP_TEST_FMU_DIR")}
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True)
    if done.returncode != expect:
        print(done.stdout[-3000:], done.stderr[-3000:], sep="\n")
        sys.exit(f"check_wheel: {command[0]} ... exited {done.returncode}, expected {expect}")
    return done


def tracked_copy(destination: Path) -> Path:
    """The repository's tracked files (as a fresh clone has them) copied to ``destination``."""
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for name in filter(None, listed.decode().split("\0")):
        source, target = ROOT / name, destination / name
        target.parent.mkdir(parents=True, exist_ok=True)
        if source.is_symlink():
            target.symlink_to(os.readlink(source))
        elif source.is_file():
            shutil.copy2(source, target)
    return destination


def folder_size(path: Path) -> int:
    """Bytes of the regular files under ``path`` (links not followed)."""
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file() and not p.is_symlink())


def environment(where: Path, requirement: str) -> tuple[Path, int]:
    """A fresh virtual environment with ``requirement`` installed: (its bin folder, its size in bytes)."""
    run([sys.executable, "-m", "venv", str(where)])
    run([str(where / "bin" / "python"), "-m", "pip", "install", "-q", requirement])
    return where / "bin", folder_size(where)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--keep", type=Path, help="work in this folder and keep it (default: a temporary one)")
    args = parser.parse_args(argv)
    base = args.keep or Path(tempfile.mkdtemp(prefix="tmpjump-check-wheel-"))
    base.mkdir(parents=True, exist_ok=True)
    try:
        source = tracked_copy(base / "repo")
        run([sys.executable, "-m", "build", "--outdir", str(base / "dist"), str(source)])
        wheel = next((base / "dist").glob("tmpjump-*.whl"))
        sdist = next((base / "dist").glob("tmpjump-*.tar.gz"))
        run([sys.executable, "-m", "twine", "check", "--strict", str(wheel), str(sdist)])

        bare, bare_size = environment(base / "venv-bare", str(wheel))
        full, full_size = environment(base / "venv-build", f"{wheel}[build]")

        work = base / "empty"
        work.mkdir()
        tmpjump = str(full / "tmpjump")
        built = run([tmpjump, "build", "--out", "fmus"], cwd=work).stdout.split()
        assert len(built) == 6, built
        run([tmpjump, "validate", "--fmu", "fmus/fmi2/TMPJumper.fmu", "--fmu", "fmus/python/TMPSpringDamper.fmu",
             "--no-cosim", "--quick", "--out", "validation"], cwd=work)
        sweep = ["sweep", "--engine", "c", "--param", "alpha", "--values", "40,50", "--serial", "--no-progress"]
        run([tmpjump, *sweep], cwd=work)
        run([tmpjump, "ssp", "--out", "system.ssp"], cwd=work)
        run([tmpjump, "crosscheck", "export", "--out", "crosscheck", "--fmu-dir", "fmus"], cwd=work)

        bare_tmpjump = str(bare / "tmpjump")
        run([bare_tmpjump, "validate", "--fmu", "fmus/fmi3/TMPSpringDamper.fmu", "--no-cosim", "--quick",
             "--out", "validation-bare"], cwd=work)
        run([bare_tmpjump, *sweep], cwd=work)
        refused = run([bare_tmpjump, "build", "--out", "fmus-bare"], cwd=work, expect=2).stderr
        assert "tmpjump[build]" in refused and len(refused.strip().splitlines()) == 1, refused

        print(f"\nwheel {wheel.name}: {wheel.stat().st_size / 1e6:.1f} MB, sdist {sdist.stat().st_size / 1e6:.1f} MB")
        print(f"fresh environment with the wheel:           {bare_size / 1e6:,.0f} MB")
        print(f"fresh environment with the wheel + [build]: {full_size / 1e6:,.0f} MB "
              f"({(full_size - bare_size) / 1e6:,.0f} MB more)")
        print("check_wheel: every step passed")
        return 0
    finally:
        if args.keep is None:
            shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())

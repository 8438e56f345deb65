"""C code generation of a robot's functions (CasADi codegen), compiled into a shared library.

``symctl export NAME --out DIR`` writes ``DIR/<name>_dynamics.c`` and ``.h`` (all functions in
one translation unit), compiles ``DIR/<name>_dynamics.so`` with the system C compiler and writes
``DIR/manifest.json`` (function names, inputs, outputs).  Load it back with
:func:`load_compiled`, which returns ``casadi.external`` functions with the same signatures.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from symctl.errors import CodegenError, InputError
from symctl.validate import refuse_floating_base

__all__ = ["EXPORTED", "export_robot", "compile_c", "c_compiler", "load_compiled"]

EXPORTED = ("mass_matrix", "rnea", "gravity", "nle", "coriolis", "forward_dynamics", "friction", "fk", "jacobian",
            "forward_dynamics_derivatives", "rnea_derivatives", "regressor", "com", "com_jacobian", "kinetic_energy",
            "potential_energy")


def c_compiler(purpose: str = "") -> str:
    """The system C compiler (cc, else gcc, else clang), or a CodegenError saying what needed it."""
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        raise CodegenError("no C compiler found (looked for cc, gcc, clang)" + (f" {purpose}" if purpose else ""))
    return cc


def compile_c(c_file: Path, so_file: Path, flags=("-O3",)) -> Path:
    cc = c_compiler()
    cmd = [cc, *flags, "-fPIC", "-shared", str(c_file), "-o", str(so_file), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise CodegenError(f"compilation failed: {' '.join(cmd)}\n{proc.stderr[-2000:]}")
    return so_file


def _staging_dir(out) -> Path:
    """A fresh directory beside ``out`` (same file system, so the final rename is atomic)."""
    if not isinstance(out, (str, os.PathLike)) or not str(out):
        raise InputError("out_dir", out if out is None or isinstance(out, str) else type(out).__name__,
                         "a directory path (str or pathlib.Path)")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("out_dir", str(out), "a directory (it is an existing file)")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(staging, 0o777 & ~umask)  # mkdtemp's 0700 would become out_dir's mode on rename
        return staging
    except OSError as exc:
        raise InputError("out_dir", str(out), f"a directory that can be created ({exc.strerror})") from None


def _publish(staging: Path, out: Path) -> None:
    """Move the finished files into ``out``: a rename of the whole directory when ``out`` does not
    exist yet, else file by file (each an atomic replace)."""
    if not out.exists():
        os.replace(staging, out)
        return
    for f in staging.iterdir():
        os.replace(f, out / f.name)
    staging.rmdir()


def export_robot(robot, out_dir, *, compile: bool = True, flags=("-O3",)) -> dict:
    """Generate (and compile) C code for every function in :data:`EXPORTED`.

    The files are written to a temporary directory beside ``out_dir`` and moved there only when
    all of them (and the compiled library) exist: a failure leaves ``out_dir`` as it was."""
    refuse_floating_base(robot, "export_robot")
    staging = _staging_dir(out_dir)
    out = Path(out_dir)
    try:
        manifest = _export_into(robot, staging, compile, flags)
        _publish(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return manifest


def _export_into(robot, out: Path, compile: bool, flags) -> dict:
    base = f"{robot.name}_dynamics"
    gen = ca.CodeGenerator(f"{base}.c", {"with_header": True})
    manifest = {"robot": robot.name, "nq": robot.nq, "joint_names": robot.joint_names,
                "ee_frame": robot.ee_frame, "library": f"{base}.so", "functions": {}}
    for name in EXPORTED:
        f = getattr(robot, name)
        ins = f.sx_in()
        g = ca.Function(f"{robot.name}_{name}", ins, f.call(ins), f.name_in(), f.name_out(), {"cse": True})
        gen.add(g)
        manifest["functions"][name] = {"symbol": g.name(), "inputs": f.name_in(), "outputs": f.name_out(),
                                       "input_sizes": [list(f.size_in(i)) for i in range(f.n_in())],
                                       "output_sizes": [list(f.size_out(i)) for i in range(f.n_out())]}
    gen.generate(str(out) + "/")
    if compile:
        compile_c(out / f"{base}.c", out / f"{base}.so", flags)
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def load_compiled(out_dir) -> dict:
    """Load an exported library: ``{name: casadi.Function}`` (``casadi.external``)."""
    out = Path(out_dir)
    mf = out / "manifest.json"
    if not mf.is_file():
        raise InputError("export directory", str(out), "a directory written by `symctl export` (manifest.json)")
    manifest = json.loads(mf.read_text())
    lib = out / manifest["library"]
    if not lib.is_file():
        raise InputError("export library", str(lib), "a compiled shared library (export with compile=True)")
    return {name: ca.external(info["symbol"], str(lib)) for name, info in manifest["functions"].items()}

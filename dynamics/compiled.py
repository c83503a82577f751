"""Compile a CasADi function to C and load it back, with an on-disk cache.

The simulator's closed-loop step is evaluated millions of times per plan;
as generated C (``-O3``) it runs 3-4 times faster than CasADi's virtual
machine.  The C source is generated from the same symbolic function, so
the two agree to rounding (tested).  Shared objects are cached under
``$RKSP_CACHE_DIR`` (default ``~/.cache/rksp``), named by a hash of the
source and the compiler command, so a vehicle is compiled once per machine.

Without a working C compiler the VM function is used instead and
:func:`compile_function` says so in its returned backend name; nothing
fails silently.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

LOG = logging.getLogger(__name__)
FLAGS = ("-O3", "-fPIC", "-shared")
VM_BACKEND = "casadi-vm"
C_BACKEND = "compiled-c"


def cache_dir() -> Path:
    """Where compiled shared objects are kept."""
    return Path(os.environ.get("RKSP_CACHE_DIR", Path.home() / ".cache" / "rksp"))


def _compiler() -> str | None:
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return candidate
    return None


def _generate(function: ca.Function, directory: Path) -> Path:
    name = f"{function.name()}.c"
    generator = ca.CodeGenerator(name, {"with_header": False})
    generator.add(function)
    old = Path.cwd()
    try:
        os.chdir(directory)
        generator.generate()
    finally:
        os.chdir(old)
    return directory / name


def compile_function(function: ca.Function) -> tuple[ca.Function, str]:
    """The function as compiled C when possible, else itself.

    Returns
    -------
    function : a CasADi function with the same signature.
    backend : ``"compiled-c"`` or ``"casadi-vm"``.
    """
    compiler = _compiler()
    if compiler is None:
        LOG.warning("no C compiler found: %s runs on the CasADi VM", function.name())
        return function, VM_BACKEND
    with tempfile.TemporaryDirectory() as tmp:
        source = _generate(function, Path(tmp))
        text = source.read_bytes()
        digest = hashlib.sha256(text + " ".join((compiler, *FLAGS)).encode()).hexdigest()[:20]
        target = cache_dir() / f"{function.name()}-{digest}.so"
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            partial = target.with_suffix(f".{os.getpid()}.tmp")
            result = subprocess.run([compiler, *FLAGS, str(source), "-o", str(partial)],
                                    capture_output=True, text=True, check=False)
            if result.returncode != 0:
                LOG.warning("compiling %s failed, using the CasADi VM: %s",
                            function.name(), result.stderr.strip()[:500])
                return function, VM_BACKEND
            partial.replace(target)
    return ca.external(function.name(), str(target)), C_BACKEND

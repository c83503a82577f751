"""Compile a CasADi function to C and load it back, with an on-disk cache.

The simulator's closed-loop step is evaluated millions of times per plan;
as generated C (``-O3``) it runs 3-4 times faster than CasADi's virtual
machine.  The C source is generated from the same symbolic function, so
the two agree to rounding (tested).  Shared objects are cached under
``$RKSP_CACHE_DIR`` (default ``~/.cache/rksp``), named by a hash of the
source and the compiler command, so a vehicle is compiled once per machine;
the least recently used beyond ``$RKSP_CACHE_MAX_FILES`` (default 400) are
deleted.

Without a working C compiler the VM function is used instead and
:func:`compile_function` says so in its returned backend name; nothing
fails silently.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

LOG = logging.getLogger(__name__)
FLAGS = ("-O3", "-fPIC", "-shared")
VM_BACKEND = "casadi-vm"
C_BACKEND = "compiled-c"


def cache_dir() -> Path:
    """Where compiled shared objects are kept (a temporary folder if the home cache
    cannot be created)."""
    preferred = Path(os.environ.get("RKSP_CACHE_DIR", Path.home() / ".cache" / "rksp"))
    try:
        preferred.mkdir(parents=True, exist_ok=True)
        return preferred
    except OSError:
        fallback = Path(tempfile.gettempdir()) / f"rksp-cache-{os.getuid()}"
        LOG.warning("cannot create %s; caching compiled code in %s", preferred, fallback)
        fallback.mkdir(parents=True, exist_ok=True)
        return fallback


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


def _target(function: ca.Function, source: Path, compiler: str, flags: tuple[str, ...]) -> Path:
    """The cache file of ``function``'s ``source`` compiled with ``compiler`` ``flags``."""
    digest = hashlib.sha256(source.read_bytes() + " ".join((compiler, *flags)).encode())
    return cache_dir() / f"{function.name()}-{digest.hexdigest()[:20]}.so"


def is_cached(function: ca.Function, optimisation: str = "-O3") -> bool:
    """Whether ``function`` compiled with ``optimisation`` is in the cache (so that
    :func:`compile_function` only loads it), or cannot be compiled at all (it falls
    back at once)."""
    compiler = _compiler()
    if compiler is None:
        return True
    with tempfile.TemporaryDirectory() as tmp:
        source = _generate(function, Path(tmp))
        return _target(function, source, compiler, (optimisation, *FLAGS[1:])).exists()


def shared_object(function: ca.Function, optimisation: str = "-O3") -> Path | None:
    """Compile ``function`` to a cached shared object; None when that is impossible.

    ``optimisation``: the compiler's optimisation flag (``-O1`` compiles the large
    derivative functions of the OCP in seconds where ``-O3`` takes minutes)."""
    compiler = _compiler()
    if compiler is None:
        LOG.warning("no C compiler found: %s runs on the CasADi VM", function.name())
        return None
    with tempfile.TemporaryDirectory() as tmp:
        source = _generate(function, Path(tmp))
        flags = (optimisation, *FLAGS[1:])
        target = _target(function, source, compiler, flags)
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            partial = target.with_suffix(f".{os.getpid()}.tmp")
            result = subprocess.run([compiler, *flags, str(source), "-o", str(partial)],
                                    capture_output=True, text=True, check=False)
            if result.returncode != 0:
                LOG.warning("compiling %s failed, using the CasADi VM: %s",
                            function.name(), result.stderr.strip()[:500])
                return None
            partial.replace(target)
            _evict(target.parent, target)
        else:
            _touch(target)
    return target


def _touch(path: Path) -> None:
    """Mark a cached object as just used (its modification time orders the eviction)."""
    with contextlib.suppress(OSError):
        os.utime(path)


def _evict(directory: Path, keep: Path) -> None:
    """Delete the least recently used shared objects beyond ``cache_limit()`` files (never
    ``keep``): every distinct vehicle, speed or current compiles its own, so a service
    taking such requests would otherwise fill the disk.  A library a process has loaded
    stays mapped after its file is gone."""
    limit = cache_limit()
    try:
        objects = sorted(directory.glob("*.so"), key=lambda p: p.stat().st_mtime)
    except OSError:
        return
    for stale in objects[:max(0, len(objects) - limit)]:
        if stale != keep:
            stale.unlink(missing_ok=True)


def cache_limit() -> int:
    """How many compiled shared objects the cache keeps: ``$RKSP_CACHE_MAX_FILES``
    (default 400, about 20 MB)."""
    text = os.environ.get("RKSP_CACHE_MAX_FILES", "")
    return int(text) if text.isdigit() and int(text) > 0 else 400


def compile_function(function: ca.Function, optimisation: str = "-O3"
                     ) -> tuple[ca.Function, str]:
    """The function as compiled C (with the ``optimisation`` flag) when possible, else
    itself.

    Returns
    -------
    function : a CasADi function with the same signature.
    backend : ``"compiled-c"`` or ``"casadi-vm"``.
    """
    library = shared_object(function, optimisation)
    if library is None:
        return function, VM_BACKEND
    return ca.external(function.name(), str(library)), C_BACKEND


class NativeFunction:
    """A compiled, dense CasADi function called through ctypes on numpy arrays.

    Skips CasADi's DM conversions, which cost as much as a 250-step rollout.
    Not thread-safe: one instance owns one work buffer.
    """

    def __init__(self, function: ca.Function, library: Path) -> None:
        for i in range(function.n_in()):
            if not function.sparsity_in(i).is_dense():
                raise ValueError(f"{function.name()}: input {i} is not dense")
        self._entry = getattr(ctypes.CDLL(str(library)), function.name())
        self._entry.restype = ctypes.c_int
        self._arg = (ctypes.c_void_p * function.sz_arg())()
        self._res = (ctypes.c_void_p * function.sz_res())()
        self._iw = np.zeros(max(function.sz_iw(), 1), dtype=np.int64)
        self._w = np.zeros(max(function.sz_w(), 1))
        self.shapes_in = [function.size_in(i) for i in range(function.n_in())]
        self.shapes_out = [function.size_out(i) for i in range(function.n_out())]
        self.name = function.name()

    def __call__(self, *inputs: np.ndarray) -> list[np.ndarray]:
        """Evaluate; inputs and outputs are column-major (CasADi's layout) arrays."""
        held = []
        for i, (value, shape) in enumerate(zip(inputs, self.shapes_in, strict=True)):
            array = np.asfortranarray(np.asarray(value, dtype=float).reshape(shape, order="F"))
            held.append(array)
            self._arg[i] = array.ctypes.data
        outputs = [np.empty(shape, order="F") for shape in self.shapes_out]
        for i, array in enumerate(outputs):
            self._res[i] = array.ctypes.data
        status = self._entry(self._arg, self._res, self._iw.ctypes.data_as(ctypes.c_void_p),
                             self._w.ctypes.data_as(ctypes.c_void_p), 0)
        if status != 0:
            raise RuntimeError(f"{self.name} returned {status}")
        return outputs


def in_column_chunks(native: NativeFunction, width: int, *inputs: np.ndarray) -> np.ndarray:
    """The first output of ``native``, a function mapped over ``width`` columns, for
    inputs (rows, n) of any number ``n`` of columns: native calls of ``width`` columns,
    the last padded with copies of its last column, the padding's output dropped."""
    n = inputs[0].shape[1]
    out = np.empty((native.shapes_out[0][0], n))
    for a in range(0, n, width):
        b = min(a + width, n)
        parts = [v[:, a:b] for v in inputs]
        if b - a < width:
            parts = [np.pad(v, ((0, 0), (0, width - (b - a))), mode="edge") for v in parts]
        out[:, a:b] = native(*parts)[0][:, :b - a]
    return out


def compile_native(function: ca.Function) -> NativeFunction | None:
    """``function`` compiled and wrapped as a :class:`NativeFunction`, or None."""
    library = shared_object(function)
    return None if library is None else NativeFunction(function, library)

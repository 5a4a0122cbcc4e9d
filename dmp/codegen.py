"""CasADi functions compiled to C: generate, gcc -O3, cache on disk, load.

The cache key is the sha256 of the serialised CasADi function, the compiler
flags and the source patch version, so a library is rebuilt exactly when one of
them changes. Without a C compiler we fall back to CasADi's own virtual
machine, and say so once.

Speed (measured in docs/performance.md):

- ``-fno-semantic-interposition``: CasADi's helpers (``casadi_fmax``,
  ``casadi_sq``, ...) have external linkage; in a ``-fPIC`` library gcc may not
  inline them unless told that they cannot be interposed. Same arithmetic.
- `patch_source` makes ``casadi_fmax`` / ``casadi_fmin`` branch-free inline
  expressions with exactly C99 ``fmax``/``fmin`` semantics (NaN ignored), so the
  max-shift of the Gaussian basis does not call libm once per basis function.
- `RawFunction` calls the library's C entry point through ctypes with
  preallocated buffers: no CasADi ``DM`` conversion per call.

Flags that change results or portability (``-ffast-math``, ``-march=native``)
are never defaults; pass them explicitly (they are part of the cache key).
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

DEFAULT_FLAGS = ("-O3", "-fno-semantic-interposition")
PORTABLE_FLAGS = ("-O2",)  # the fallback when a compiler rejects the default flags
# bump when `patch_source` changes, so cached libraries are rebuilt
PATCH_VERSION = "1"

_warned_no_compiler = False
_loaded: dict[str, ca.Function] = {}

# C99 fmax/fmin return the other argument when one is NaN; these expressions do
# the same without a libm call: (x > y || y != y) ? x : y picks x when y is NaN
# and y when x is NaN (the comparison is then false).
_PATCHES = (
    ("return fmax(x, y);", "return (x > y || y != y) ? x : y;"),
    ("return fmin(x, y);", "return (x < y || y != y) ? x : y;"),
)


class CompileError(RuntimeError):
    """The C compiler rejected a source or its flags (its message is in the text)."""


def cache_dir() -> Path:
    """``$CDMP_CACHE_DIR``, else ``~/.cache/cdmp``."""
    root = os.environ.get("CDMP_CACHE_DIR") or os.path.join(Path.home(), ".cache", "cdmp")
    return Path(root) / "compiled"


def compiler() -> str | None:
    """The C compiler to use (``$CC``, else gcc, else cc), or None."""
    return _compiler(os.environ.get("CC"), os.environ.get("PATH"))


@functools.lru_cache(maxsize=8)
def _compiler(cc: str | None, path: str | None) -> str | None:
    # a PATH search per rollout cost a third of a small rollout; keyed by what it reads
    if cc:
        found = shutil.which(cc, path=path)
        if found:
            return found
        # $CC names the compiler the user wants: never silently another one
        warnings.warn(f"cdmp: $CC={cc} is not an executable compiler; falling back to gcc or "
                      "cc from PATH", RuntimeWarning, stacklevel=4)
    for cand in ("gcc", "cc"):
        found = shutil.which(cand, path=path)
        if found:
            return found
    return None


def function_hash(fn: ca.Function) -> str:
    return hashlib.sha256(fn.serialize().encode()).hexdigest()


def patch_source(text: str) -> str:
    """Generated C with libm-free ``casadi_fmax``/``casadi_fmin`` (same values)."""
    for old, new in _PATCHES:
        text = text.replace(old, new)
    return text


def library_key(fn: ca.Function, flags: tuple[str, ...]) -> str:
    """Cache key of the compiled library of `fn` built with `flags`."""
    parts = (function_hash(fn), " ".join(flags), sys.platform, PATCH_VERSION)
    return hashlib.sha256("|".join(parts).encode()).hexdigest()[:32]


def library_path(fn: ca.Function, flags: tuple[str, ...] = DEFAULT_FLAGS) -> Path | None:
    """Path of the cached shared library of `fn`, generated and compiled if missing.

    Returns None (after one warning per process) when no C compiler exists.
    """
    global _warned_no_compiler
    if compiler() is None:
        if not _warned_no_compiler:
            warnings.warn("cdmp: no C compiler found (gcc/cc/$CC); rolling out on CasADi's "
                          "virtual machine (slower)", RuntimeWarning, stacklevel=3)
            _warned_no_compiler = True
        return None
    name = fn.name()
    out = cache_dir() / f"{name}_{library_key(fn, flags)}.so"
    if out.exists():
        return out

    def source(tmp: Path) -> Path:
        src = tmp / f"{name}.c"
        cg = ca.CodeGenerator(src.name, {"with_header": False})
        cg.add(fn)
        cg.generate(str(tmp) + os.sep)
        src.write_text(patch_source(src.read_text()))
        return src

    try:
        _build(source, out, flags)
    except CompileError as err:  # not CasADi's own errors: those are not the flags' fault
        if tuple(flags) == PORTABLE_FLAGS:
            raise
        # e.g. a compiler without -fno-semantic-interposition: slower code, not none
        warnings.warn(f"cdmp: {compiler()} rejected {' '.join(flags)}; compiling with "
                      f"{' '.join(PORTABLE_FLAGS)} ({str(err)[:200]})",
                      RuntimeWarning, stacklevel=3)
        return library_path(fn, PORTABLE_FLAGS)
    return out


def source_library_path(name: str, text: str, flags: tuple[str, ...],
                        identity: str = "") -> Path | None:
    """Path of the cached shared library of the C source `text`, compiled if missing.

    None when no compiler exists; CompileError (with the compiler's message) when the
    compiler rejects the source or the flags. Keyed like `library_key` (the source, the
    flags, the platform), and by the compiler's path and `identity`: whatever else the
    build depends on (the CPU, for ``-march=native``).
    """
    cc = compiler()
    if cc is None:
        return None
    parts = (hashlib.sha256(text.encode()).hexdigest(), " ".join(flags), sys.platform, cc,
             identity)
    key = hashlib.sha256("|".join(parts).encode()).hexdigest()[:32]
    out = cache_dir() / f"{name}_{key}.so"
    if not out.exists():
        def source(tmp: Path) -> Path:
            src = tmp / f"{name}.c"
            src.write_text(text)
            return src

        _build(source, out, flags)
    return out


def _build(source, out: Path, flags: tuple[str, ...]) -> None:
    """Compile the C file that `source(tmp_dir)` writes into the shared library `out`,
    atomically: a concurrent run never loads a half-written .so."""
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out.parent) as tmp:
        src = source(Path(tmp))
        lib = Path(tmp) / out.name
        cmd = [compiler(), *flags, "-shared", "-fPIC", "-o", str(lib), str(src), "-lm"]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise CompileError(f"cdmp: C compilation failed: {res.stderr.strip()[:500]}")
        os.replace(lib, out)


def compile_function(fn: ca.Function, *,
                     flags: tuple[str, ...] = DEFAULT_FLAGS) -> tuple[ca.Function, bool]:
    """Compiled twin of `fn` (same name, inputs and outputs), or `fn` itself without gcc.

    Returns
    -------
    function : casadi.Function
        ``casadi.external`` over a cached shared library, or `fn`.
    compiled : bool
        Whether `function` is the compiled library.
    """
    path = library_path(fn, flags)
    if path is None:
        return fn, False
    key = str(path)
    if key not in _loaded:
        _loaded[key] = ca.external(fn.name(), key)
    return _loaded[key], True


class RawFunction:
    """The C entry point of a compiled CasADi function, called through ctypes.

    Inputs and outputs are caller-owned, C-contiguous float64 arrays holding each
    argument's nonzeros in CasADi's column-major order (for a dense (r, c) matrix
    pass an array of shape (c, r), or any array with r * c elements). Nothing is
    allocated per call: this is the calling convention of a hand-written C loop.
    One instance owns one work array: do not call it from two threads at once.

    Parameters
    ----------
    path : Path
        Shared library made by `library_path`.
    name : str
        Function name (the exported symbol).
    """

    def __init__(self, path: Path, name: str):
        self.lib = ctypes.CDLL(str(path))
        self._fn = getattr(self.lib, name)
        self._fn.restype = ctypes.c_int
        self._fn.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int]
        work = getattr(self.lib, f"{name}_work")
        sizes = [ctypes.c_longlong() for _ in range(4)]  # casadi_int is long long
        if work(*[ctypes.byref(s) for s in sizes]):
            raise RuntimeError(f"cdmp: {name}_work failed")
        n_arg, n_res, n_iw, n_w = (max(int(s.value), 1) for s in sizes)
        self.name, self.work_sizes = name, (n_arg, n_res, n_iw, n_w)
        n_in = getattr(self.lib, f"{name}_n_in")
        n_out = getattr(self.lib, f"{name}_n_out")
        n_in.restype = n_out.restype = ctypes.c_longlong
        self.n_in, self.n_out = int(n_in()), int(n_out())
        self.nnz_in = [self._nnz(name, "in", i) for i in range(self.n_in)]
        self.nnz_out = [self._nnz(name, "out", i) for i in range(self.n_out)]
        self._arg = (ctypes.c_void_p * n_arg)()
        self._res = (ctypes.c_void_p * n_res)()
        self._iw = np.zeros(n_iw, dtype=np.int64)
        self._w = np.zeros(n_w)
        self._call = (ctypes.addressof(self._arg), ctypes.addressof(self._res),
                      self._iw.ctypes.data, self._w.ctypes.data, 0)

    def _nnz(self, name: str, side: str, i: int) -> int:
        """Number of nonzeros of argument i from the library's compressed sparsity.

        CasADi writes ``{nrow, ncol, 1}`` for a dense pattern, else
        ``{nrow, ncol, colind[0..ncol], row...}`` with ``colind[0] = 0``.
        """
        sp = getattr(self.lib, f"{name}_sparsity_{side}")
        sp.restype = ctypes.POINTER(ctypes.c_longlong)
        sp.argtypes = [ctypes.c_longlong]
        p = sp(i)
        nrow, ncol = int(p[0]), int(p[1])
        return nrow * ncol if int(p[2]) == 1 else int(p[2 + ncol])

    def bind(self, inputs: list[np.ndarray], outputs: list[np.ndarray]) -> None:
        """Point the argument tables at these buffers (kept alive by the caller)."""
        if len(inputs) != self.n_in or len(outputs) != self.n_out:
            raise ValueError(f"expected {self.n_in} inputs and {self.n_out} outputs")
        for i, a in enumerate(inputs):
            _check_buffer(a, self.nnz_in[i])
            self._arg[i] = a.ctypes.data
        for i, a in enumerate(outputs):
            _check_buffer(a, self.nnz_out[i])
            self._res[i] = a.ctypes.data
        self._bound = (inputs, outputs)

    def c_entry(self) -> tuple[int, tuple[int, int, int, int]]:
        """(function address, (sz_arg, sz_res, sz_iw, sz_w)) for C code that calls the
        function itself with the CasADi signature ``int f(const double **arg, double **res,
        long long *iw, double *w, int mem)``, through tables and work arrays of its own
        (not this instance's, which `bind` and `run` use). The caller keeps this instance
        alive (it holds the library). Refused for a function that needs CasADi memory
        (checkout / alloc_mem), which such a caller would not manage."""
        if hasattr(self.lib, f"{self.name}_alloc_mem") or hasattr(self.lib, f"{self.name}_init"):
            raise ValueError(f"cdmp: {self.name} needs CasADi memory; call it through run()")
        return ctypes.cast(self._fn, ctypes.c_void_p).value, self.work_sizes

    def run(self) -> None:
        """Evaluate into the bound output buffers."""
        if self._fn(*self._call):
            raise RuntimeError("cdmp: compiled function returned an error")

    def __call__(self, inputs: list[np.ndarray], outputs: list[np.ndarray]) -> None:
        self.bind(inputs, outputs)
        self.run()


def _check_buffer(a: np.ndarray, nnz: int) -> None:
    # a wrong size would make the C code read or write out of bounds
    if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous):
        raise TypeError("expected a C-contiguous float64 numpy array")
    if a.size != nnz:
        raise ValueError(f"expected a buffer of {nnz} doubles, got {a.size}")


def raw_function(fn: ca.Function, flags: tuple[str, ...] = DEFAULT_FLAGS) -> RawFunction | None:
    """`RawFunction` over the compiled library of `fn`, or None without a compiler."""
    path = library_path(fn, flags)
    return None if path is None else RawFunction(path, fn.name())

"""ctypes binding of `dmp/forcing_kernel.c`: the open loop's forcing and recurrence in C.

`load()` compiles the source once per machine into the cdmp cache (`dmp.codegen`) and
returns a `ForcingKernel`, or None without a C compiler. It builds with ``-march=native``
(the kernel's vector width follows the target: 2x faster than the baseline build at
(50, 60), docs/performance.md) and keys the library by the CPU's identity as well, so a
cache directory shared by different machines never hands one a library built for another.
Where /proc/cpuinfo does not tell that identity, or the compiler rejects
``-march=native``, it gets a baseline build.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import warnings
from pathlib import Path

import numpy as np

from dmp import codegen

SOURCE = Path(__file__).with_name("forcing_kernel.c")
Q = 16  # stage points per chunk, as in the C source
BAND = -50.0  # log of the smallest term carried for weights of one size (forcing_kernel.c)
KINDS = {"discrete": 0, "rhythmic": 1}
_d = ctypes.POINTER(ctypes.c_double)
_long = ctypes.c_long


def _ptr(a: np.ndarray | None):
    return None if a is None else a.ctypes.data_as(_d)


def _check(a: np.ndarray, size: int, name: str, out: bool = False) -> None:
    # the C code trusts every size: check them here, where a wrong one is a Python error
    if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous):
        raise TypeError(f"{name}: expected a C-contiguous float64 array")
    if a.size < size:
        raise ValueError(f"{name}: expected at least {size} doubles, got {a.size}")
    if out and not a.flags.writeable:
        raise ValueError(f"{name}: expected a writeable array (the kernel writes it)")


def _separate(outputs: dict, inputs: dict) -> None:
    # the C code declares every pointer restrict: an output may not overlap anything else
    for i, (name, a) in enumerate(outputs.items()):
        others = list(outputs.items())[i + 1:] + list(inputs.items())
        for other, b in others:
            if b is not None and np.may_share_memory(a, b):
                raise ValueError(f"{name}: overlaps {other}")


def band_for(weights: np.ndarray) -> float:
    """The kernel's band for these weights (N, n): BAND, widened by the log of how far the
    largest row norm stands out from the median one (invariant under a R modulation), so
    the terms left out change the forcing by less than 2e-22 N of the median row."""
    norms = np.sqrt(np.einsum("ij,ij->i", weights, weights)) if weights.size else np.zeros(0)
    # the median from the sorted norms (np.median would import numpy.ma: 25 ms on first use)
    srt, n = np.sort(norms), norms.size
    top, mid = ((float(srt[-1]), 0.5 * float(srt[(n - 1) // 2] + srt[n // 2])) if n
                else (0.0, 0.0))
    if not np.isfinite(top):
        return BAND  # non-finite weights: NaN/inf reach the forcing either way
    if top == 0.0:
        return BAND
    if mid == 0.0:
        return -701.0  # below the clip: every basis function is carried
    return max(BAND - float(np.log(max(1.0, top / mid))), -701.0)


class ForcingKernel:
    """The compiled entry points (see the comments in forcing_kernel.c)."""

    def __init__(self, path: Path):
        self.path = path
        self.lib = lib = ctypes.CDLL(str(path))
        lib.cdmp_exp.argtypes = [_long, _d, _d]
        lib.cdmp_exp.restype = None
        lib.cdmp_leaf_forcing.argtypes = [ctypes.c_int, _long, _long, _d, _long, _d, _d, _d,
                                          _d, _long, _d, _d, _long, _d, ctypes.c_double, _d,
                                          _d]
        lib.cdmp_leaf_forcing.restype = None
        lib.cdmp_recurrence.argtypes = [_long, _long, _d, _d, _d, _d]
        lib.cdmp_recurrence.restype = None
        _vp = ctypes.c_void_p
        lib.cdmp_stage_loop.argtypes = [_vp, _long, _long, _long, _d, _d, _d, _d, _d, _vp, _vp,
                                        _vp, _vp]
        lib.cdmp_stage_loop.restype = ctypes.c_int
        lib.cdmp_kernel_lanes.restype = ctypes.c_int
        self.lanes = int(lib.cdmp_kernel_lanes())  # doubles per vector in this build

    def exp(self, x: np.ndarray) -> np.ndarray:
        """The kernel's exp, elementwise (for x in [-708, 709])."""
        x = np.ascontiguousarray(x, dtype=float)
        out = np.empty_like(x)
        self.lib.cdmp_exp(x.size, _ptr(x), _ptr(out))
        return out

    @staticmethod
    def work_size(n_basis: int, n: int) -> int:
        return (n_basis + n) * Q

    def leaf_forcing(self, kind: str, phase: np.ndarray, column: int, c1: np.ndarray,
                     c2: np.ndarray | None, h: np.ndarray, coef: np.ndarray | None,
                     coef_column: int, MT: np.ndarray, cst: np.ndarray, G: np.ndarray,
                     W: np.ndarray, work: np.ndarray, band: float | None = None):
        """A call (no arguments) that adds one leaf's stage inputs, combined by the stage
        gains G (2, 4), into W; the sizes are checked once, here. The call keeps every
        array alive; the caller keeps them in place (fill them, never rebind them).

        phase (n_points, P): all leaves' phases at the stage points, step-major; this
        leaf's start at `column`. coef (n_points, L) or None (the coefficient is 1), this
        leaf's at `coef_column`. MT (N, n), cst (n,), W (n_points / 4, 2 n), work
        (`work_size`); `band` defaults to `band_for(MT)` (pass it when MT is filled later).
        """
        if kind not in KINDS:
            raise ValueError(f"kind: expected one of {sorted(KINDS)}, got {kind!r}")
        if phase.ndim != 2 or MT.ndim != 2:
            raise ValueError("phase and MT: expected 2-d arrays")
        n_points, stride = phase.shape
        nb, n = MT.shape
        width = 1 if kind == "discrete" else 2
        if n_points % 4 or not 0 <= column <= stride - width:
            raise ValueError("phase: expected 4 stage points per step and the leaf's columns")
        _check(phase, n_points * stride, "phase")
        for name, a in (("c1", c1), ("h", h)) + ((("c2", c2),) if width == 2 else ()):
            _check(a, nb, name)
        _check(MT, nb * n, "MT")
        _check(cst, n, "cst")
        _check(G, 8, "G")
        _check(W, n_points // 4 * 2 * n, "W", out=True)
        _check(work, self.work_size(nb, n), "work", out=True)
        coef_ptr, coef_stride = None, 0
        if coef is not None:
            if coef.ndim != 2 or coef.shape[0] != n_points or not 0 <= coef_column < coef.shape[1]:
                raise ValueError("coef: expected one row per stage point (n_points, L)")
            _check(coef, coef.size, "coef")
            coef_stride = coef.shape[1]
            coef_ptr = coef[:, coef_column:].ctypes.data_as(_d)  # the view keeps coef alive
        _separate({"W": W, "work": work}, {"phase": phase, "c1": c1, "c2": c2, "h": h,
                                           "coef": coef, "MT": MT, "cst": cst, "G": G})
        band = band_for(MT) if band is None else float(band)
        return functools.partial(
            self.lib.cdmp_leaf_forcing, KINDS[kind], n_points, stride,
            phase[:, column:].ctypes.data_as(_d), nb, _ptr(c1),
            _ptr(c2 if width == 2 else c1), _ptr(h), coef_ptr, coef_stride, _ptr(MT),
            _ptr(cst), n, _ptr(G), band, _ptr(W), _ptr(work))

    def recurrence(self, r: np.ndarray, v0: np.ndarray, W: np.ndarray, Y: np.ndarray,
                   n_steps: int):
        """A call (no arguments) that writes Y[k] = (y, z) after step k of
        ``v+ = R v + W[k]``; r = R row by row (4,). Kept alive as for `leaf_forcing`."""
        n = v0.size // 2
        _check(r, 4, "r")
        _check(v0, 2 * n, "v0")
        _check(W, n_steps * 2 * n, "W")
        _check(Y, n_steps * 2 * n, "Y", out=True)
        _separate({"Y": Y}, {"r": r, "v0": v0, "W": W})
        return functools.partial(self.lib.cdmp_recurrence, n_steps, n, _ptr(r), _ptr(v0),
                                 _ptr(W), _ptr(Y))


    def stage_loop(self, step, ph0: np.ndarray, times: np.ndarray, S: np.ndarray,
                   C: np.ndarray, Ph: np.ndarray, extra: tuple = ()):
        """A call (no arguments, returns the status) that runs the compiled step function
        `step` (a `dmp.codegen.RawFunction` of `dmp.openloop.stage_step_function`) over
        ``len(times)`` steps from ph0: stage phases into S (4 S, P), coefficients into C
        (4 S, L), the phase after each step into Ph (S, P). `extra` are the step's further
        inputs (constant over the steps; filled in place between calls). Kept alive as
        for `leaf_forcing` (and `step` with it)."""
        n_steps, P = times.size, ph0.size
        L = C.shape[1] if C.ndim == 2 else -1
        for i, a in enumerate(extra):
            _check(a, 0, f"extra[{i}]")
        sizes_in = [P, 1] + [a.size for a in extra]
        if step.nnz_in != sizes_in or step.nnz_out != [P, 4 * P, 4 * L]:
            raise ValueError(f"step: expected {sizes_in} -> (P,), (P, 4), (L, 4) with P = {P}, "
                             f"L = {L}; got {step.nnz_in} -> {step.nnz_out}")
        _check(ph0, P, "ph0")
        _check(times, n_steps, "times")
        _check(S, 4 * n_steps * P, "S", out=True)
        _check(C, 4 * n_steps * L, "C", out=True)
        _check(Ph, n_steps * P, "Ph", out=True)
        _separate({"S": S, "C": C, "Ph": Ph},
                  {"ph0": ph0, "times": times, **{f"extra[{i}]": a for i, a in enumerate(extra)}})
        fn, (n_arg, n_res, n_iw, n_w) = step.c_entry()
        # the loop's own tables and work: a bind() or run() of `step` cannot reach them
        arg, res = (ctypes.c_void_p * n_arg)(), (ctypes.c_void_p * n_res)()
        for i, a in enumerate(extra):
            arg[2 + i] = a.ctypes.data  # the loop sets only the phase and the time
        iw, w = np.zeros(n_iw, dtype=np.int64), np.zeros(n_w)
        call = functools.partial(self.lib.cdmp_stage_loop, fn, n_steps, P, L, _ptr(ph0),
                                 _ptr(times), _ptr(S), _ptr(C), _ptr(Ph),
                                 ctypes.addressof(arg), ctypes.addressof(res), iw.ctypes.data,
                                 w.ctypes.data)
        call.keep = (step, extra, arg, res, iw, w)  # the library, inputs, tables, work
        return call


FLAG_SETS = (("-O3", "-march=native"), ("-O3",))  # best first


def cpu_identity() -> str | None:
    """What ``-march=native`` depends on: the CPU's model and feature flags, hashed; None
    where /proc/cpuinfo does not list them (then only the baseline build is used)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return None
    fields = ("model name", "flags", "Features", "CPU implementer", "CPU architecture",
              "CPU variant", "CPU part")
    keep = [line for line in text.splitlines() if line.split(":")[0].strip() in fields]
    if not any(line.split(":")[0].strip() in ("flags", "Features") for line in keep):
        return None
    ident = "\n".join(dict.fromkeys(keep))  # one line per kind (cores repeat them)
    return hashlib.sha256(ident.encode()).hexdigest()[:16]


@functools.lru_cache(maxsize=4)
def _load(cache: str, cc: str | None) -> ForcingKernel | None:
    if cc is None:
        return None
    text = SOURCE.read_text()
    errors = []
    cpu = cpu_identity()
    for flags in FLAG_SETS:
        ident = ""
        if "-march=native" in flags:
            if cpu is None:
                continue  # nothing to key a native build by: it could reach another CPU
            ident = cpu
        try:
            return ForcingKernel(codegen.source_library_path("cdmp_forcing", text, flags, ident))
        except (RuntimeError, OSError) as err:  # e.g. a compiler without -march=native
            errors.append(str(err))
    warnings.warn(f"cdmp: the forcing kernel did not compile ({errors[-1][:300]}); "
                  "rolling out through the closed-loop function", RuntimeWarning, stacklevel=3)
    return None


def load() -> ForcingKernel | None:
    """The compiled kernel, or None when there is no compiler or it rejects the source."""
    return _load(str(codegen.cache_dir()), codegen.compiler())

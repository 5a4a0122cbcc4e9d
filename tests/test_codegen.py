"""dmp.codegen: compiled twins of CasADi functions, and a fallback for picky compilers."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from dmp import codegen

needs_cc = pytest.mark.skipif(codegen.compiler() is None, reason="no C compiler")


def _fn(name):
    x = ca.SX.sym("x", 3)
    return ca.Function(name, [x], [ca.exp(-x) * ca.fmax(x, 0.5) + ca.sin(x)])


@needs_cc
def test_compiled_twin_matches_the_virtual_machine(tmp_path, monkeypatch):
    monkeypatch.setenv("CDMP_CACHE_DIR", str(tmp_path))
    fn = _fn("cg_same")
    twin, compiled = codegen.compile_function(fn)
    assert compiled
    x = np.array([-1.0, 0.3, 2.0])
    np.testing.assert_array_equal(np.array(twin(x)), np.array(fn(x)))


@needs_cc
def test_rejected_flags_fall_back_to_portable_ones(tmp_path, monkeypatch):
    monkeypatch.setenv("CDMP_CACHE_DIR", str(tmp_path))
    fn = _fn("cg_fallback")
    with pytest.warns(RuntimeWarning, match="rejected"):
        path = codegen.library_path(fn, ("-O3", "-fno-such-flag-in-any-compiler"))
    assert path is not None and path.exists()
    assert path == codegen.library_path(fn, codegen.PORTABLE_FLAGS)


@needs_cc
def test_portable_flags_failing_is_an_error(tmp_path, monkeypatch):
    monkeypatch.setenv("CDMP_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(codegen, "PORTABLE_FLAGS", ("-fno-such-flag-in-any-compiler",))
    with pytest.raises(RuntimeError, match="C compilation failed"):
        codegen.library_path(_fn("cg_fail"), codegen.PORTABLE_FLAGS)


def test_no_compiler_rolls_out_on_the_virtual_machine(monkeypatch):
    monkeypatch.setattr(codegen, "compiler", lambda: None)
    monkeypatch.setattr(codegen, "_warned_no_compiler", False)
    fn = _fn("cg_vm")
    with pytest.warns(RuntimeWarning, match="no C compiler"):
        twin, compiled = codegen.compile_function(fn)
    assert twin is fn and not compiled

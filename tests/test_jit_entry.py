"""vfix._jit.compiled_entry: the machine-code entry of a kernel, its argument check and the
fallback to the dispatcher when numba's internals are missing."""

from __future__ import annotations

import types
import warnings

import numpy as np
import pytest
from numba import njit

from vfix import _jit
from vfix._jit import CompiledEntry, EntryFallbackWarning, compiled_entry
from vfix.errors import ConfigurationError


def _kernel():  # type: ignore[no-untyped-def]
    """A fresh kernel (its own dispatcher: monkeypatching it touches no other test)."""

    @njit(cache=False)
    def scaled_sum(q, w, flag):  # type: ignore[no-untyped-def]
        s = 0.0
        for i in range(q.shape[0]):
            s += q[i] * w[i]
        return -s if flag else s

    return scaled_sum


Q = np.arange(1.0, 7.0)
W = np.linspace(0.5, 3.0, 6)


def test_entry_runs_the_kernel_and_names_its_arguments() -> None:
    k = _kernel()
    entry = compiled_entry(k, (Q, W, False))
    assert isinstance(entry, CompiledEntry) and entry.compiled
    assert entry.names == ("q", "w", "flag")
    assert entry(Q, W, False) == k(Q, W, False) == float(Q @ W)
    assert entry(Q, W, True) == -float(Q @ W)
    ro = W.copy()
    ro.flags.writeable = False
    entry.check(Q, ro, False)  # read-only passes for writable (the kernel only reads)
    assert entry.checked(Q, ro, True) == -float(Q @ W)


@pytest.mark.parametrize(
    ("bad", "got"),
    [
        (np.arange(6), "int64"),  # wrong dtype (the entry would reinterpret the bits)
        (np.linspace(0.0, 1.0, 12)[::2], "A"),  # not C-contiguous
        (np.ones((1, 6)), "2d"),  # wrong number of dimensions
        ([1.0] * 6, "list"),
    ],
)
def test_check_names_the_wrong_argument_and_the_expected_type(bad: object, got: str) -> None:
    entry = compiled_entry(_kernel(), (Q, W, False))
    with pytest.raises(ConfigurationError) as info:
        entry.check(Q, bad, False)
    msg = str(info.value)
    assert "argument 1 ('w')" in msg and "scaled_sum" in msg
    assert "array(float64, 1d, C)" in msg and got in msg.split("got", 1)[1]
    assert info.value.name == "w"
    with pytest.raises(ConfigurationError, match="argument 1"):
        entry.checked(Q, bad, False)


def test_check_refuses_a_wrong_scalar_and_a_wrong_count() -> None:
    entry = compiled_entry(_kernel(), (Q, W, False))
    with pytest.raises(ConfigurationError, match=r"argument 2 \('flag'\)"):
        entry.check(Q, W, 1.5)
    with pytest.raises(ConfigurationError, match="takes 3 arguments, got 2"):
        entry.check(Q, W)


def test_environment_switch_checks_every_call(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(_jit.CHECK_ENV, "1")
    entry = compiled_entry(_kernel(), (Q, W, False))
    assert entry(Q, W, False) == float(Q @ W)
    with pytest.raises(ConfigurationError, match="argument 0 \\('q'\\)"):
        entry(np.arange(6), W, False)
    monkeypatch.setenv(_jit.CHECK_ENV, "0")
    fast = compiled_entry(_kernel(), (Q, W, False))
    assert fast(Q, W, False) == float(Q @ W)  # unchecked: no Python frame in between
    assert type(fast).__call__ is not CompiledEntry.checked


def test_bind_time_errors_name_the_argument() -> None:
    k = _kernel()
    with pytest.raises(ConfigurationError, match=r"argument 1 of .*numba cannot type object"):
        compiled_entry(k, (Q, object(), False))
    with pytest.raises(ConfigurationError, match="cannot be compiled for the argument types"):
        compiled_entry(k, (Q, "not an array", False))


def test_fallback_without_overloads_mapping(monkeypatch: pytest.MonkeyPatch) -> None:
    k = _kernel()
    k(Q, W, False)
    monkeypatch.setattr(_jit, "_warned_fallback", False)
    monkeypatch.setattr(k, "overloads", object())  # a numba whose dispatcher lacks it
    with pytest.warns(EntryFallbackWarning, match="dispatcher"):
        entry = compiled_entry(k, (Q, W, False))
    assert not entry.compiled
    assert entry(Q, W, True) == -float(Q @ W)
    with pytest.raises(ConfigurationError, match="argument 0"):
        entry.check(np.ones((2, 3)), W, False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # warned once per process, not per kernel
        compiled_entry(k, (Q, W, False))


def test_fallback_without_entry_point(monkeypatch: pytest.MonkeyPatch) -> None:
    k = _kernel()
    k(Q, W, False)
    sig = next(iter(k.overloads))
    monkeypatch.setattr(_jit, "_warned_fallback", False)
    monkeypatch.setattr(k, "overloads", {sig: types.SimpleNamespace()})
    with pytest.warns(EntryFallbackWarning, match="entry_point"):
        entry = compiled_entry(k, (Q, W, False))
    assert not entry.compiled and entry(Q, W, False) == float(Q @ W)

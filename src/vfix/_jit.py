"""Say when numba compiles: the first-run notice of the command line.

vfix's per-sample kernels are numba functions compiled on first use and cached on disk
(``cache=True``: in ``__pycache__`` beside the sources, or in ``$NUMBA_CACHE_DIR``). A fresh
install's first ``vfix run`` therefore spends tens of seconds compiling before (and, when a law
is first engaged, during) the simulation; later runs load the compiled code from the cache.

:class:`CompileNotice` is a listener on numba's ``"numba:compile"`` events (fired only on a cache
miss, i.e. a real compilation): on the first one it writes one line (``compiling control
kernels, once, ~N s``), then at most one progress line every ``interval`` seconds (functions
compiled so far, seconds spent, the function being compiled), and on :meth:`CompileNotice.close`
one summary line. When everything comes from the cache it writes nothing.

Every compilation is also kept as a :class:`CompileRecord` (function, signature, seconds with
and without the callees it compiled, nesting depth): :attr:`CompileNotice.records`. With
``VFIX_COMPILE_LOG=<file>`` in the environment, :func:`compile_notice` writes them to that file
as JSON lines when its block exits (also with ``--quiet``, which only silences the messages):
the profile of a first run (which entries a run compiles, which callee under which entry, where
the seconds go); ``tests/test_first_run.py`` asserts on it.

Example::

    with compile_notice():
        run_scenario("paper-ex4")
"""

from __future__ import annotations

import contextlib
import inspect
import json
import os
import sys
import threading
import time
import warnings
from collections.abc import Iterator
from typing import Any, NamedTuple, TextIO

import numba
from numba.core import event as _event

from vfix.errors import ConfigurationError

__all__ = [
    "CHECK_ENV",
    "COMPILE_LOG_ENV",
    "FIRST_RUN_ESTIMATE_S",
    "CompileNotice",
    "CompileRecord",
    "CompiledEntry",
    "EntryFallbackWarning",
    "compile_notice",
    "compiled_entry",
    "note_wait",
]

#: Typical compile time [s] of the kernels one scenario needs on a fresh install (the notice's
#: "~N s" until this machine has measured the command, see :func:`compile_notice`): numba
#: compiles single-threaded; measured on a quiet 2-core machine (CPU seconds of the first run
#: minus the warm run), ~72 s for table1-static-hard-surface-dynamic (robot, plant, surface
#: coordinates and the dynamic law), ~120 s for paper-ex4 (admittance, forbidden region,
#: kinematic laws on surfaces and intersection curves). A loaded machine takes longer.
FIRST_RUN_ESTIMATE_S = 90.0


COMPILE_LOG_ENV = "VFIX_COMPILE_LOG"
"""Environment variable: a file that :func:`compile_notice` writes every
:class:`CompileRecord` of its block to, one JSON object per line (appended)."""


class CompileRecord(NamedTuple):
    """One numba compilation (one function for one signature; a cache miss).

    Attributes:
        name: ``module.qualname`` of the compiled Python function.
        signature: the argument types, as numba prints them.
        seconds: wall time of the compilation [s], callees compiled meanwhile included.
        own_seconds: ``seconds`` minus the callees' compilations [s] (typing, lowering and
            LLVM of this function with its callees' code linked in).
        depth: 0 for a compilation started from Python (an entry), else the number of
            enclosing compilations (a callee compiled while typing its caller).
        entry: ``name`` of the outermost compilation this one happened in (itself at depth 0).
    """

    name: str
    signature: str
    seconds: float
    own_seconds: float
    depth: int
    entry: str


def _name(event: Any) -> str:
    """``module.qualname`` of the function an event compiles (best effort)."""
    data = event.data or {}
    fn = getattr(data.get("dispatcher"), "py_func", None)
    if fn is None:
        return "?"
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', '?')}"


def _count(n: int) -> str:
    return f"{n} function" if n == 1 else f"{n} functions"


class CompileNotice(_event.Listener):
    """A numba compile-event listener that reports compilation on a text stream (stderr).

    Args:
        stream: where to write (default ``sys.stderr`` at the time of each write).
        interval: minimum seconds between two progress lines (rate limit).
        estimate_s: the "~N s" of the first line [s] (default :data:`FIRST_RUN_ESTIMATE_S`).
        prefix: start of every line.

    Attributes:
        count: functions (one per signature) compiled so far, nested ones included.
        seconds: wall time spent in outermost compilations so far [s].
        names: ``module.qualname`` of every compiled function, in order of completion.
        records: a :class:`CompileRecord` per compiled function, in order of completion.
        silent: True to keep the records and write no line (``--quiet`` with
            ``VFIX_COMPILE_LOG``).
    """

    def __init__(
        self,
        stream: TextIO | None = None,
        interval: float = 5.0,
        estimate_s: float | None = None,
        prefix: str = "vfix: ",
    ) -> None:
        self._stream = stream
        self.interval = float(interval)
        self.estimate_s = FIRST_RUN_ESTIMATE_S if estimate_s is None else float(estimate_s)
        self.prefix = prefix
        self.count = 0
        self.seconds = 0.0
        self.names: list[str] = []
        self.records: list[CompileRecord] = []
        self.silent = False
        self._open: list[list[Any]] = []  # [name, signature, start, callee seconds] per level
        self._depth = 0
        self._t_outer = 0.0
        self._last_line = -1e9
        self._announced = False
        self._lock = threading.RLock()

    @property
    def stream(self) -> TextIO:
        return self._stream if self._stream is not None else sys.stderr

    def _write(self, text: str) -> None:
        if self.silent:
            return
        s = self.stream
        tty = bool(getattr(s, "isatty", lambda: False)())
        # on a terminal, start on a clean line (a progress bar may be drawn with "\r")
        s.write(("\r\x1b[K" if tty else "") + self.prefix + text + "\n")
        s.flush()

    def on_start(self, event: Any) -> None:
        with self._lock:
            now = time.perf_counter()
            if self._depth == 0:
                self._t_outer = now
                if not self._announced:
                    self._announced = True
                    self._last_line = now
                    self._write(
                        f"compiling control kernels, once, ~{self.estimate_s:.0f} s "
                        "(later runs load them from the numba cache)"
                    )
            data = event.data or {}
            self._open.append([_name(event), str(data.get("args", "")), now, 0.0])
            self._depth += 1

    def on_end(self, event: Any) -> None:
        with self._lock:
            now = time.perf_counter()
            self._depth = max(self._depth - 1, 0)
            self.count += 1
            self.names.append(_name(event))
            if self._open:
                name, sig, t0, callees = self._open.pop()
                dt = now - t0
                if self._open:
                    self._open[-1][3] += dt
                entry = self._open[0][0] if self._open else name
                self.records.append(
                    CompileRecord(name, sig, dt, dt - callees, len(self._open), entry)
                )
            if self._depth == 0:
                self.seconds += now - self._t_outer
                if now - self._last_line >= self.interval:
                    self._last_line = now
                    short = self.names[-1].rsplit(".", 1)[-1]
                    self._write(
                        f"  ... {_count(self.count)} compiled, {self.seconds:.0f} s (last: {short})"
                    )

    def add_wait(self, seconds: float) -> None:
        """Count ``seconds`` [s] spent waiting for kernels another process compiles (a first
        run's compile-ahead children) as compile time: :attr:`seconds`, the summary line and
        the recorded "~N s" include it."""
        with self._lock:
            self.seconds += max(float(seconds), 0.0)

    def write_log(self, path: str | os.PathLike[str], fields: dict[str, Any] | None = None) -> None:
        """Append :attr:`records` to ``path``, one JSON object per line (the field names of
        :class:`CompileRecord`, plus ``fields`` in every line, e.g. the compile-ahead child's
        ``{"process": "compile-ahead 0"}``). Nothing is written when nothing was compiled."""
        with self._lock:
            if not self.records:
                return
            with open(path, "a", encoding="utf-8") as f:
                for rec in self.records:
                    f.write(json.dumps({**rec._asdict(), **(fields or {})}) + "\n")

    def close(self) -> None:
        """Write the summary line (only if anything was compiled)."""
        with self._lock:
            if self.count:
                self._write(
                    f"compiled {_count(self.count)} in {self.seconds:.0f} s; cached for later runs"
                )


_ACTIVE: list[CompileNotice] = []  # the notices of the compile_notice blocks now open


def note_wait(seconds: float) -> None:
    """Tell every open :func:`compile_notice` that the process waited ``seconds`` [s] for
    kernels compiled in another process (:meth:`CompileNotice.add_wait`)."""
    for notice in list(_ACTIVE):
        notice.add_wait(seconds)


@contextlib.contextmanager
def compile_notice(
    stream: TextIO | None = None,
    interval: float = 5.0,
    estimate_s: float | None = None,
    enabled: bool = True,
    key: str | None = None,
    log_fields: dict[str, Any] | None = None,
) -> Iterator[CompileNotice | None]:
    """Within the block, report numba compilations with a :class:`CompileNotice`.

    Yields the listener (None when ``enabled`` is false and ``VFIX_COMPILE_LOG`` is not set:
    then nothing is installed; with it set, a silent listener that only keeps the records). The
    summary line is written when the block exits, also on an exception, and the records are
    appended to the ``VFIX_COMPILE_LOG`` file if that is set.

    ``key`` names the command (e.g. ``"run paper-ex4"``): when the block started on a cold
    cache (:func:`vfix._cache.cache_is_cold`) and exits normally, its compile seconds are
    recorded for ``key`` in the cache directory, and a later block with the same key and no
    ``estimate_s`` announces that measured figure as its "~N s" (else
    :data:`FIRST_RUN_ESTIMATE_S`). ``log_fields`` are added to every line of the log.
    """
    log = os.environ.get(COMPILE_LOG_ENV, "")
    if not enabled and not log:
        yield None
        return
    cold = False
    if key:
        from vfix import _cache

        cold = _cache.cache_is_cold()
        if estimate_s is None:
            estimate_s = _cache.compile_seconds(key)
    notice = CompileNotice(stream=stream, interval=interval, estimate_s=estimate_s)
    notice.silent = not enabled
    _event.register("numba:compile", notice)
    _ACTIVE.append(notice)
    try:
        yield notice
        if cold and notice.count:
            from vfix import _cache

            _cache.record_compile_seconds(key, notice.seconds)
    finally:
        _event.unregister("numba:compile", notice)
        _ACTIVE.remove(notice)
        notice.close()
        if log:
            try:
                notice.write_log(log, log_fields)
            except OSError as exc:
                warnings.warn(f"{COMPILE_LOG_ENV}={log!r}: {exc}", RuntimeWarning, stacklevel=3)


def python_function(kernel: Any) -> Any:
    """The pure-Python function behind a numba kernel (``kernel.py_func``), or ``kernel`` itself
    when numba's JIT is disabled (``NUMBA_DISABLE_JIT=1``: ``njit`` then returns the function).

    The generic paths for user-supplied Python callables run the one written algorithm this way
    instead of a second copy of it.
    """
    return getattr(kernel, "py_func", kernel)


CHECK_ENV = "VFIX_CHECK_ENTRIES"
"""Environment variable: set to ``1`` to check the argument types of every call of every
:class:`CompiledEntry` (a debugging aid; the check costs more than numba's dispatcher)."""


class EntryFallbackWarning(RuntimeWarning):
    """numba's internals that :func:`compiled_entry` uses are missing (another numba version):
    the kernel is called through its dispatcher (correct, a little slower)."""


_warned_fallback = False


def _fallback(kernel: Any, why: str) -> None:
    global _warned_fallback
    if not _warned_fallback:
        _warned_fallback = True
        warnings.warn(
            f"vfix._jit.compiled_entry: numba {numba.__version__} {why}; kernels such as "
            f"{_qualname(kernel)} are called through numba's dispatcher instead (same results, "
            "a little slower per call)",
            EntryFallbackWarning,
            stacklevel=3,
        )


def _qualname(kernel: Any) -> str:
    fn = getattr(kernel, "py_func", kernel)
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', repr(fn))}"


def _arg_name(entry: CompiledEntry, i: int) -> str:
    names = entry.names
    return f"argument {i} ({names[i]!r})" if names and i < len(names) else f"argument {i}"


def _same_kind(expected: Any, got: Any) -> bool:
    """True if a value typed ``got`` may be passed where the entry unboxes ``expected``: equal
    types, or arrays that differ only in being read-only (the kernels only read those)."""
    if got == expected:
        return True
    copy = getattr(got, "copy", None)
    if copy is not None and hasattr(got, "mutable") and hasattr(expected, "mutable"):
        try:
            return copy(readonly=not expected.mutable) == expected
        except TypeError:  # pragma: no cover - array types of other numba versions
            return False
    return False


class CompiledEntry:
    """The machine-code entry of a numba kernel for one signature (see :func:`compiled_entry`).

    Calling it (``entry(*args)``) runs the kernel without the dispatcher's typing of the
    arguments and without checking them; :meth:`check` compares arguments with the bound
    signature and raises naming the first that differs; :meth:`checked` checks, then calls.
    With ``VFIX_CHECK_ENTRIES=1`` in the environment every call is checked.

    Attributes:
        kernel: the numba dispatcher.
        signature: the numba types of the bound arguments (a tuple).
        names: the arguments' names (the kernel's parameters), for the error messages.
        compiled: False when numba's internals were missing and calls go to the dispatcher.
    """

    __slots__ = ("compiled", "kernel", "names", "signature")

    def __init__(self, kernel: Any, signature: tuple[Any, ...], compiled: bool) -> None:
        self.kernel = kernel
        self.signature = signature
        self.compiled = compiled
        try:
            params = tuple(inspect.signature(python_function(kernel)).parameters)
        except (TypeError, ValueError):  # pragma: no cover - not a Python function
            params = ()
        self.names = params

    def __call__(self, *args: Any) -> Any:  # replaced per entry (see _bind): documentation only
        """Run the kernel on ``args`` (unchecked)."""
        raise NotImplementedError  # pragma: no cover

    def check(self, *args: Any) -> None:
        """Raise unless ``args`` have the bound signature's types (numba's ``typeof``: dtype,
        dimensions, C-contiguity; a read-only array passes for a writable one).

        Raises:
            ConfigurationError: the wrong number of arguments, or the first argument whose
                type differs, named with the expected and the given type.
        """
        from numba import typeof

        sig = self.signature
        if len(args) != len(sig):
            raise ConfigurationError(
                f"{_qualname(self.kernel)} takes {len(sig)} arguments, got {len(args)}",
                name="args",
                value=len(args),
            )
        for i, (a, want) in enumerate(zip(args, sig, strict=True)):
            try:
                got = typeof(a)
            except ValueError:
                got = type(a).__name__
            if not _same_kind(want, got):
                raise ConfigurationError(
                    f"{_arg_name(self, i)} of {_qualname(self.kernel)} must be {want}, got {got}",
                    name=self.names[i] if i < len(self.names) else f"args[{i}]",
                    value=a,
                )

    def checked(self, *args: Any) -> Any:
        """:meth:`check`, then the call."""
        self.check(*args)
        return self._call(*args)  # type: ignore[attr-defined]


def _bind(kernel: Any, signature: tuple[Any, ...], call: Any, compiled: bool) -> CompiledEntry:
    """A :class:`CompiledEntry` whose call is ``call`` itself (a class per entry, so that
    ``entry(*args)`` costs one C-level call, no Python frame), or checked per call when
    ``VFIX_CHECK_ENTRIES`` is set."""
    body: dict[str, Any] = {"__slots__": (), "_call": staticmethod(call)}
    if os.environ.get(CHECK_ENV, "") not in ("", "0"):
        body["__call__"] = CompiledEntry.checked
    else:
        body["__call__"] = staticmethod(call)
    cls = type("CompiledEntry", (CompiledEntry,), body)
    return cls(kernel, signature, compiled)


def compiled_entry(kernel: Any, args: tuple[Any, ...]) -> Any:
    """The machine-code entry of ``kernel`` (a numba dispatcher) for arguments typed as ``args``.

    Calling it skips the dispatcher's typing of every argument (about 0.06 µs each, 0.7 µs for
    the eleven of a kinematic path sample; more for a structured-array record). It unboxes its
    arguments as the types of ``args`` without checking them, so the caller passes only arrays
    of exactly those kinds (the same dtypes, dimensions and C-contiguity; read-only or not does
    not matter to a kernel that only reads them): a wrong kind is not detected per call (numba
    reinterprets an int64 array as float64, a 2-d array as 1-d). :meth:`CompiledEntry.check`
    compares arguments with the bound types once (at the caller's bind time) and raises a
    :class:`~vfix.errors.ConfigurationError` naming the argument and the expected type;
    ``VFIX_CHECK_ENTRIES=1`` checks every call. The arguments' types are taken once, here.

    Returns a :class:`CompiledEntry`. With numba's JIT disabled it is ``kernel`` itself. If
    numba's internals this relies on (``dispatcher.overloads[sig].entry_point``) are missing,
    an :class:`EntryFallbackWarning` is issued once and the entry calls the dispatcher.

    Raises:
        ConfigurationError: an argument numba cannot type, or a signature the kernel cannot be
            compiled for (named).
    """
    overloads = getattr(kernel, "overloads", None)
    if overloads is None:  # NUMBA_DISABLE_JIT=1: njit returned the function
        return kernel
    from numba import typeof
    from numba.core.errors import TypingError

    sig = []
    for i, a in enumerate(args):
        try:
            sig.append(typeof(a))
        except ValueError as exc:
            raise ConfigurationError(
                f"argument {i} of {_qualname(kernel)}: numba cannot type {type(a).__name__} {a!r}",
                name=f"args[{i}]",
                value=a,
            ) from exc
    sig_t = tuple(sig)
    get = getattr(overloads, "get", None)
    if get is None:
        _fallback(kernel, "has no dispatcher.overloads mapping")
        return _bind(kernel, sig_t, kernel, False)
    cres = get(sig_t)
    if cres is None:
        try:
            kernel.compile(sig_t)
        except TypingError as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ConfigurationError(
                f"{_qualname(kernel)} cannot be compiled for the argument types "
                f"({', '.join(str(t) for t in sig_t)}): {first}",
                name="args",
                value=sig_t,
            ) from exc
        cres = kernel.overloads.get(sig_t)
    ep = getattr(cres, "entry_point", None)
    if ep is None or not callable(ep):
        _fallback(kernel, "compile results have no entry_point")
        return _bind(kernel, sig_t, kernel, False)
    return _bind(kernel, sig_t, ep, True)

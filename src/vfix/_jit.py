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

Example::

    with compile_notice():
        run_scenario("paper-ex4")
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Iterator
from typing import Any, TextIO

from numba.core import event as _event

__all__ = ["FIRST_RUN_ESTIMATE_S", "CompileNotice", "compile_notice", "compiled_entry"]

#: Typical compile time [s] of the kernels one scenario needs on a fresh install (the notice's
#: "~N s"): numba compiles single-threaded; measured in CPU seconds of the first run, 60-70 s for
#: one law family (table1-static-hard-surface-dynamic: robot, plant, surface coordinates and the
#: dynamic law), 105-120 s for paper-ex4 (admittance, forbidden region, kinematic laws on
#: surfaces and intersection curves). A loaded machine takes longer.
FIRST_RUN_ESTIMATE_S = 90.0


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
        self._depth = 0
        self._t_outer = 0.0
        self._last_line = -1e9
        self._announced = False
        self._lock = threading.RLock()

    @property
    def stream(self) -> TextIO:
        return self._stream if self._stream is not None else sys.stderr

    def _write(self, text: str) -> None:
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
            self._depth += 1

    def on_end(self, event: Any) -> None:
        with self._lock:
            now = time.perf_counter()
            self._depth = max(self._depth - 1, 0)
            self.count += 1
            self.names.append(_name(event))
            if self._depth == 0:
                self.seconds += now - self._t_outer
                if now - self._last_line >= self.interval:
                    self._last_line = now
                    short = self.names[-1].rsplit(".", 1)[-1]
                    self._write(
                        f"  ... {_count(self.count)} compiled, {self.seconds:.0f} s (last: {short})"
                    )

    def close(self) -> None:
        """Write the summary line (only if anything was compiled)."""
        with self._lock:
            if self.count:
                self._write(
                    f"compiled {_count(self.count)} in {self.seconds:.0f} s; cached for later runs"
                )


@contextlib.contextmanager
def compile_notice(
    stream: TextIO | None = None,
    interval: float = 5.0,
    estimate_s: float | None = None,
    enabled: bool = True,
) -> Iterator[CompileNotice | None]:
    """Within the block, report numba compilations with a :class:`CompileNotice`.

    Yields the listener (None when ``enabled`` is false: then nothing is installed). The
    summary line is written when the block exits, also on an exception.
    """
    if not enabled:
        yield None
        return
    notice = CompileNotice(stream=stream, interval=interval, estimate_s=estimate_s)
    _event.register("numba:compile", notice)
    try:
        yield notice
    finally:
        _event.unregister("numba:compile", notice)
        notice.close()


def python_function(kernel: Any) -> Any:
    """The pure-Python function behind a numba kernel (``kernel.py_func``), or ``kernel`` itself
    when numba's JIT is disabled (``NUMBA_DISABLE_JIT=1``: ``njit`` then returns the function).

    The generic paths for user-supplied Python callables run the one written algorithm this way
    instead of a second copy of it.
    """
    return getattr(kernel, "py_func", kernel)


def compiled_entry(kernel: Any, args: tuple[Any, ...]) -> Any:
    """The machine-code entry of ``kernel`` (a numba dispatcher) for arguments typed as ``args``.

    Calling it skips the dispatcher's typing of every argument (about 0.06 µs each, 0.7 µs for
    the eleven of a kinematic path sample; microseconds for a structured-array record, which
    numba's C dispatcher does not fingerprint). It unboxes its arguments as the types of
    ``args`` without checking them, so the caller passes only arrays of exactly those kinds
    (the same dtypes, dimensions and C-contiguity; read-only or not does not matter to a kernel
    that only reads them). With numba's JIT disabled it is ``kernel`` itself.
    """
    overloads = getattr(kernel, "overloads", None)
    if overloads is None:  # NUMBA_DISABLE_JIT=1: njit returned the function
        return kernel
    from numba import typeof

    sig = tuple(typeof(a) for a in args)
    cres = overloads.get(sig)
    if cres is None:
        kernel.compile(sig)
        cres = kernel.overloads[sig]
    return cres.entry_point

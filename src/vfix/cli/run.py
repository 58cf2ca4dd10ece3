"""``vfix run``: :func:`vfix.scenarios.run.run_scenario` and the process's exit code.

Exit codes of ``vfix run`` (:func:`exit_code`): 0 ok, 2 refused before simulating (bad file,
key or option), 3 failed or aborted by an error, 130 Ctrl-C, 143 SIGTERM. ``run_scenario``
and ``Terminated`` live in :mod:`vfix.scenarios.run` (imported here under their old names).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any

from vfix.errors import OutputError
from vfix.scenarios.run import Terminated, run_scenario

__all__ = [
    "EXIT_ABORTED",
    "EXIT_FAILED",
    "EXIT_REFUSED",
    "EXIT_SIGINT",
    "EXIT_SIGTERM",
    "Terminated",
    "exit_code",
    "run_scenario",
    "sigterm_raises",
]

EXIT_REFUSED = 2
EXIT_FAILED = 3
EXIT_ABORTED = 3
EXIT_SIGINT = 130
EXIT_SIGTERM = 143


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` (main thread only; else no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Terminated("terminated by SIGTERM")

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def exit_code(metrics: dict[str, Any] | None = None, exc: BaseException | None = None) -> int:
    """The process exit code of a run outcome (module docstring)."""
    if isinstance(exc, KeyboardInterrupt):
        return EXIT_SIGINT
    if isinstance(exc, Terminated):
        return EXIT_SIGTERM
    if isinstance(exc, OutputError):
        return EXIT_FAILED
    if exc is not None:
        if metrics is not None or getattr(exc, "log", None) is not None:
            return EXIT_ABORTED
        return EXIT_REFUSED
    if metrics is not None and metrics.get("status") != "ok":
        return EXIT_FAILED
    return 0

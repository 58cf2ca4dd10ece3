"""A dependency-free progress bar for the terminal (stderr)."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    """``ProgressBar(total)(done)`` redraws at most ``rate`` times per second."""

    def __init__(
        self, total: float, label: str = "", stream: TextIO | None = None, rate: float = 10.0
    ) -> None:
        self.total = max(float(total), 1e-12)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.interval = 1.0 / rate
        self.start = time.perf_counter()
        self._last = 0.0
        self.enabled = self.stream.isatty() if hasattr(self.stream, "isatty") else False

    def __call__(self, done: float) -> None:
        now = time.perf_counter()
        if not self.enabled or (now - self._last < self.interval and done < self.total):
            return
        self._last = now
        frac = min(max(done / self.total, 0.0), 1.0)
        width = 30
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        elapsed = now - self.start
        speed = done / elapsed if elapsed > 0 else 0.0
        self.stream.write(
            f"\r{self.label} [{bar}] {100 * frac:5.1f}%  {done:6.2f}/{self.total:.2f} s sim"
            f"  {speed:5.1f}x real time"
        )
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()

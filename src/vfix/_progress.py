"""Dependency-free progress bars for the terminal (stderr): a run's and a campaign's."""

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


class CampaignBar:
    """Progress of a campaign: trials done, failures and the running worst case (stderr).

    Called with a :class:`vfix.campaign.campaign.CampaignProgress` after every trial; redraws a
    bar on a terminal, else prints a line at every tenth of the trials.
    """

    def __init__(self, label: str = "", stream: TextIO | None = None, rate: float = 4.0) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.interval = 1.0 / rate
        self.start = time.perf_counter()
        self._last = -1e9
        self._step = -1
        self.tty = self.stream.isatty() if hasattr(self.stream, "isatty") else False

    def __call__(self, state: object) -> None:
        total = max(int(getattr(state, "total", 1)), 1)
        done = int(getattr(state, "done", 0))
        now = time.perf_counter()
        step = (10 * done) // total
        if self.tty:
            if now - self._last < self.interval and done < total:
                return
        elif step == self._step and done < total:
            return
        self._last, self._step = now, step
        worst = getattr(state, "worst", None)
        w = "-" if worst is None else f"{worst:.4g} (trial {getattr(state, 'worst_trial', '?')})"
        width = 30
        fill = int(width * done / total)
        line = (
            f"{self.label} [{'#' * fill}{'-' * (width - fill)}] {done}/{total} trials, "
            f"{getattr(state, 'failures', 0)} failed, {getattr(state, 'violations', 0)} over the "
            f"bound, worst {getattr(state, 'metric', '')} {w}, {now - self.start:.0f} s"
        )
        self.stream.write(("\r" + line) if self.tty else (line + "\n"))
        self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()

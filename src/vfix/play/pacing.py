"""Wall-clock pacing of the simulated control loop: real-time factor and missed periods.

The playground runs plant and controller in chunks of control periods. :class:`RealTimePacer`
says how many periods are due at a wall-clock instant: period k (t_k = k · dt of simulated
time) is due once ``now − t_start >= (k + 1) · dt``. When the loop falls more than
``max_lag`` behind (a slow machine, a busy browser), the periods beyond that lag are *missed*:
they are skipped — the simulation clock slips against the wall clock instead of racing to
catch up — and counted in :attr:`RealTimePacer.missed`. The real-time factor is simulated
time over wall time in a sliding window (1.0 when the loop keeps up).
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable

from vfix._validate import as_positive

__all__ = ["RealTimePacer"]


class RealTimePacer:
    """Decides how many control periods to simulate now (see the module docstring).

    Args:
        dt: control period [s] (> 0).
        max_lag: largest lag [s] behind the wall clock that is made up; older periods are
            missed (default 50 ms).
        window: length [s] of the real-time-factor window (default 2 s).
        clock: a monotonic clock in seconds (default :func:`time.perf_counter`).
    """

    def __init__(
        self,
        dt: float,
        *,
        max_lag: float = 0.05,
        window: float = 2.0,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        self.dt = as_positive(dt, "dt")
        self.max_lag = as_positive(max_lag, "max_lag")
        self.window = as_positive(window, "window")
        self._clock = clock
        self.restart()

    def restart(self) -> None:
        """Start counting from now: no period done, none missed, the window emptied."""
        now = self._clock()
        self._t0 = now
        self.done_periods = 0
        self.missed = 0
        self._paused_at: float | None = None
        self._history: deque[tuple[float, int]] = deque([(now, 0)])

    @property
    def paused(self) -> bool:
        """True between :meth:`pause` and :meth:`resume`."""
        return self._paused_at is not None

    def pause(self) -> None:
        """Stop the clock: no periods fall due until :meth:`resume` (nothing is missed)."""
        if self._paused_at is None:
            self._paused_at = self._clock()

    def resume(self) -> None:
        """Restart the clock where :meth:`pause` stopped it."""
        if self._paused_at is not None:
            now = self._clock()
            self._t0 += now - self._paused_at
            self._history = deque([(now, self.done_periods)])
            self._paused_at = None

    def due(self) -> int:
        """Periods to simulate now (>= 0); periods lagging more than ``max_lag`` are missed."""
        if self._paused_at is not None:
            return 0
        elapsed = self._clock() - self._t0
        owed = math.floor(elapsed / self.dt + 1e-9) - (self.done_periods + self.missed)
        keep = max(1, math.floor(self.max_lag / self.dt))
        if owed > keep:
            self.missed += owed - keep
            owed = keep
        return max(0, owed)

    def done(self, n: int) -> None:
        """Record that n periods were simulated."""
        self.done_periods += int(n)
        now = self._clock()
        self._history.append((now, self.done_periods))
        while len(self._history) > 2 and now - self._history[1][0] >= self.window:
            self._history.popleft()

    def seconds_until_due(self, n: int = 1) -> float:
        """Wall time [s] until n more periods are due (0 if they are already)."""
        if self._paused_at is not None:
            return self.dt * n
        target = self._t0 + (self.done_periods + self.missed + n) * self.dt
        return max(0.0, target - self._clock())

    @property
    def realtime_factor(self) -> float:
        """Simulated time over wall time in the last ``window`` seconds (NaN before any)."""
        (t_a, k_a), (t_b, k_b) = self._history[0], self._history[-1]
        if t_b <= t_a:
            return math.nan
        return (k_b - k_a) * self.dt / (t_b - t_a)

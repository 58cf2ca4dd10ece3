"""Real-time factor and missed periods of ``vfix play`` with a browser connected.

    python tools/play_realtime.py paper-ex1 paper-ex4 [--seconds 20] [--no-browser]

For each scenario: start the playground on a free local port, open it in the browser test's
headless Chromium (software WebGL: the browser competes for the same cores), wait until the
page shows the numbers, then for ``--seconds`` move the hand on a 2 cm circle around the start
pose and count the periods simulated and missed (:class:`vfix.play.pacing.RealTimePacer`).
Prints simulated time / wall time over the whole window and the missed periods.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from vfix.play.app import serve
from vfix.play.browser import launch_chromium


def measure(app, seconds: float) -> tuple[float, int, int]:
    """(real-time factor, missed periods, periods simulated) over ``seconds`` of wall time."""
    p0 = app.session.readout().p_tcp
    pacer = app.pacer
    done0, missed0, t0 = pacer.done_periods, pacer.missed, time.perf_counter()
    while (now := time.perf_counter()) - t0 < seconds:
        a = 2.0 * math.pi * (now - t0) / 4.0
        app.move_hand(p0 + 0.02 * np.array([math.cos(a) - 1.0, math.sin(a), 0.0]))
        time.sleep(0.05)
    wall = time.perf_counter() - t0
    done, missed = pacer.done_periods - done0, pacer.missed - missed0
    return done * app.session.dt / wall, missed, done


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", default=["paper-ex1", "paper-ex4"])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--no-browser", action="store_true")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    print(f"cores: {os.cpu_count()}, load average: {os.getloadavg()}")
    for name in args.scenarios:
        with tempfile.TemporaryDirectory() as tmp:
            app = serve(name, port=0, block=False, out_dir=Path(tmp) / "rec")
            try:
                if args.no_browser:
                    time.sleep(1.0)
                    rtf, missed, done = measure(app, args.seconds)
                else:
                    with sync_playwright() as pw:
                        ctx = launch_chromium(pw, Path(tmp) / "profile")
                        page = ctx.new_page()
                        page.set_default_timeout(120_000)
                        page.goto(app.url)
                        page.get_by_text("real-time factor").wait_for()
                        time.sleep(2.0)
                        rtf, missed, done = measure(app, args.seconds)
                        ctx.close()
            finally:
                app.stop()
        print(
            f"{name}: real-time factor {rtf:.3f}, missed periods {missed} of "
            f"{done + missed} ({100 * missed / max(done + missed, 1):.2f} %) over "
            f"{args.seconds:.0f} s, browser {'no' if args.no_browser else 'yes'}; "
            f"load average {os.getloadavg()[0]:.1f}"
        )


if __name__ == "__main__":
    main()

"""Screenshot of ``vfix play`` for the README, taken by the browser test's headless Chromium.

    python tools/play_screenshot.py [SCENARIO] [--out docs/figures/play.png]

Starts the playground on a free local port, moves the hand into the fixture (and, on a
guidance fixture, pushes across it) so that the force arrow, the trace and the plots show,
and saves a screenshot of the whole page.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from vfix.play.app import serve
from vfix.play.browser import launch_chromium


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="paper-ex4")
    ap.add_argument("--out", type=Path, default=Path("docs/figures/play.png"))
    ap.add_argument("--hand", type=float, nargs=3, default=(-0.12, -0.02, -0.23),
                    help="hand displacement from the start pose [m]")  # fmt: skip
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        app = serve(args.scenario, port=0, block=False, out_dir=Path(tmp) / "rec")
        try:
            with sync_playwright() as pw:
                ctx = launch_chromium(pw, Path(tmp) / "profile", width=1280, height=800)
                page = ctx.new_page()
                page.set_default_timeout(120_000)
                page.goto(app.url)
                page.get_by_text("real-time factor").wait_for()
                p0 = app.session.readout().p_tcp
                for k in range(1, 41):  # drag the hand over 2 s
                    app.move_hand(p0 + np.asarray(args.hand) * k / 40)
                    time.sleep(0.05)
                if app.session.manifold is not None:
                    app.push("normal")
                time.sleep(5.0)
                for close in page.locator("button.mantine-Notification-closeButton").all():
                    close.click()  # the "software WebGL" notice of a GPU-less machine
                time.sleep(0.5)
                args.out.parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(args.out))
                ctx.close()
        finally:
            app.stop()
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

"""``vfix play`` end to end: the viser server, driven by a real headless browser.

Debian's ``chromium`` (``.ci/run`` installs it) through Playwright, with software WebGL. The
page must really draw, the push button must move the tool across the soft fixture of
Example 1 by τ⊥/k⊥ (read from the page), and a recording made while the hand handle is moved
must show the tool following it along the circle. Also: the server listens on 127.0.0.1 only
by default, a taken port and a bad scenario give one-line errors.
"""

from __future__ import annotations

import io
import re
import socket
import time
from pathlib import Path

import numpy as np
import pytest

from vfix.cli.main import main
from vfix.play.app import PortInUse, serve
from vfix.play.browser import launch_chromium
from vfix.play.session import HISTORY_RATE
from vfix.sim.log import SimLog

DEVIATION = re.compile(r"deviation \|ξ\| = ([-\d.]+) mm · predicted τ⊥/k⊥ = ([-\d.]+) mm")


def _listening_addresses(port: int) -> set[str]:
    """Local addresses of the TCP sockets listening on ``port`` (from /proc/net/tcp{,6})."""
    found = set()
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(name).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if state == "0A" and int(p, 16) == port:  # 0A = LISTEN
                if len(addr) == 8:
                    found.add(socket.inet_ntoa(bytes.fromhex(addr)[::-1]))
                else:
                    found.add(addr)
    return found


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    app = serve("paper-ex1", port=0, block=False, out_dir=tmp_path_factory.mktemp("rec"))
    yield app
    app.stop()


@pytest.fixture(scope="module")
def page(app, tmp_path_factory):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        ctx = launch_chromium(pw, tmp_path_factory.mktemp("chromium-profile"), 800, 560)
        page = ctx.new_page()
        page.set_default_timeout(90_000)
        page.goto(app.url)
        page.get_by_text("real-time factor").wait_for()
        yield page
        ctx.close()


def _readings(page, seconds: float, pushing: bool = False) -> np.ndarray:
    """(deviation, predicted) [mm] pairs read from the page for ``seconds`` (with ``pushing``:
    only those shown while the page says a push is on)."""
    out = []
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        text = page.get_by_text("real-time factor").inner_text()
        m = DEVIATION.search(text)
        if m and ("pushing" in text) == pushing:
            out.append((float(m.group(1)), float(m.group(2))))
        time.sleep(0.1)
    return np.asarray(out)


def test_server_listens_on_loopback_only_by_default(app):
    assert app.host == "127.0.0.1"
    assert _listening_addresses(app.port) == {"127.0.0.1"}
    assert app.url == f"http://localhost:{app.port}"


def test_page_draws_the_scene(page):
    from PIL import Image

    png = page.locator("canvas").first.screenshot()
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)
    assert img.shape[0] > 200 and img.shape[1] > 200
    colours = np.unique(img.reshape(-1, 3)[::7], axis=0)
    assert len(colours) > 100, "the canvas is (nearly) uniform: WebGL drew nothing"
    assert img.std() > 10.0


def test_push_button_moves_the_tool_across_the_soft_fixture_by_tau_over_k(app, page):
    rest = _readings(page, 0.6)
    assert len(rest) > 0
    app._push_time.value = 3.0  # the panel's push duration [s] (force: 20 N, ramps 0.2 s)
    page.get_by_role("button", name="Push normal").click()
    page.get_by_text("pushing").wait_for()
    time.sleep(0.5)  # ramp and settling (d⊥/k⊥ = 30 ms)
    # joint stiction makes ξ wander by ±0.5 mm about τ⊥/k⊥ at rest: average over 1.8 s
    pushed = _readings(page, 1.8, pushing=True)
    assert len(pushed) >= 4
    change = pushed[:, 0].mean() - rest[:, 0].mean()
    predicted = pushed[:, 1].mean()  # τ⊥/k⊥ with the operator force the page shows
    assert change == pytest.approx(predicted, rel=0.2)
    # and what the stiffnesses alone predict: 20 N shared by k⊥ and the hand's K_h
    k = app.session.fixture_stiffness + app.session.hand_params["stiffness"]
    assert change == pytest.approx(1e3 * 20.0 / k, rel=0.25)


def test_moving_the_hand_records_the_tool_following_the_circle(app, page):
    session = app.session
    circle = session.manifold
    time.sleep(1.2)  # the push is over
    assert "pushing" not in page.inner_text("body")
    page.get_by_role("button", name="Record").click()
    page.get_by_text("recording…").wait_for()
    th0 = circle.closest_point(session.readout().p_tcp).theta
    for k in range(1, 31):  # 0.3 rad (4.5 cm) along the circle in 1.5 s
        app.move_hand(circle.point_at(th0 + 0.3 * k / 30))
        time.sleep(0.05)
    time.sleep(0.8)
    page.get_by_role("button", name="Stop and save").click()
    page.get_by_text("saved").wait_for()
    log = SimLog.load(app.recordings[-1])
    proj = [circle.closest_point(p) for p in log.p_tcp[::10]]
    th = np.array([pr.theta for pr in proj])
    assert th.max() - th0 > 0.2, "the tool did not follow the hand along the circle"
    assert max(pr.distance for pr in proj) < 2e-3
    assert log.meta["scenario"] == "paper-ex1"


def test_taken_port_and_bad_scenario_are_one_line_errors(app, capsys):
    with pytest.raises(PortInUse, match=f"port {app.port} on 127.0.0.1 is already in use"):
        serve("paper-ex1", port=app.port, block=False)
    assert main(["play", "paper-ex9"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vfix: error: ") and "paper-ex9" in err and "Traceback" not in err
    assert main(["play", "--port", str(app.port)]) == 2
    assert "already in use" in capsys.readouterr().err


def test_replay_shows_the_recorded_run(app):
    path = app.recordings[-1]
    log = SimLog.load(path)
    replay = serve(log=path, port=0, block=False)  # the scenario comes from the log's meta
    try:
        assert replay.session.scenario.name == "paper-ex1"
        replay._replay_t = 0.5
        time.sleep(0.4)
        status = replay._status.content
        assert "replay: t = " in status
        i = int(np.searchsorted(log.t, log.t[0] + 0.5))  # the sample the slider selects
        assert f"replay: t = {log.t[i]:.2f} s" in status
        dist = replay.session.manifold.closest_point(log.p_tcp[i]).distance
        m = re.search(r"deviation \|ξ\| = \*\*([\d.]+) mm", status)
        assert float(m.group(1)) == pytest.approx(1e3 * dist, abs=2e-3)
        series = replay.session.series(log)
        assert len(series["t"]) == pytest.approx(len(log) * log.dt * HISTORY_RATE, abs=1)
    finally:
        replay.stop()


def test_controls_rebuild_the_fixture_and_report_bad_input_in_the_panel(app):
    from vfix.play.session import FixtureSettings

    assert app.apply(FixtureSettings(level="hard"))
    assert app.session.level == "hard" and app.session.t < 0.1  # rebuilt, restarted
    assert not app.apply(FixtureSettings(level="hard", law="kinematic", tangential_mass=-1.0))
    assert "m must be > 0" in app.last_error and app.session.level == "hard"
    assert not app.load("paper-ex9")
    assert "no built-in scenario 'paper-ex9'" in app.last_error
    assert app.session.scenario.name == "paper-ex1"
    assert app.load("paper-ex4")
    assert app.session.region is not None and "SURFACE:dome" in app.session.mode_names
    time.sleep(0.5)
    assert app.session.t > 0.2  # the new scenario runs


def test_ctrl_c_stops_the_command_cleanly(tmp_path, capsys):
    import os
    import signal
    import threading

    with socket.socket() as probe:  # a free port for the command
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]

    returned = threading.Event()
    resent = []

    def loops() -> int:
        return sum(t.name == "vfix-play-_view_loop" for t in threading.enumerate())

    before = loops()  # other apps of this module may be running

    def serving() -> bool:
        return loops() > before and bool(_listening_addresses(port))

    def interrupt() -> None:  # Ctrl-C once the command serves (its threads run)
        t_end = time.monotonic() + 120.0
        while not serving() and time.monotonic() < t_end:
            time.sleep(0.1)
        time.sleep(0.3)
        os.kill(os.getpid(), signal.SIGINT)
        if not returned.wait(30.0):  # swallowed: end the command anyway, and fail below
            resent.append(True)
            os.kill(os.getpid(), signal.SIGINT)

    th = threading.Thread(target=interrupt, daemon=True)
    th.start()
    code = main(["play", "paper-ex1", "--port", str(port), "--out", str(tmp_path)])
    returned.set()
    th.join()
    assert not resent, "the first Ctrl-C did not stop the command"
    out = capsys.readouterr().out
    assert code == 0
    assert f"vfix play: paper-ex1 at http://localhost:{port}" in out and "stopping" in out
    time.sleep(0.5)
    assert not _listening_addresses(port)  # the server is gone
    assert loops() == before  # its threads ended

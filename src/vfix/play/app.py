"""The viser UI of ``vfix play``: 3-D scene, hand handle, controls, live plots, replay.

All state lives in :class:`vfix.play.session.PlaySession` (testable without a browser); this
module draws it and forwards the user's input. Two threads besides viser's own: the loop
thread advances the session paced to the wall clock (:class:`~vfix.play.pacing.RealTimePacer`)
and the view thread pushes the scene and the numbers to the browser at about 20 Hz.

Needs the extra ``pip install 'vfix[play]'`` (viser, yourdfpy); without it
:func:`serve` raises :class:`~vfix.errors.MissingDependency`.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import math
import socket
import threading
import time
import warnings
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

from vfix.errors import ConfigurationError, MissingDependency, VfixError
from vfix.play import geometry as geo
from vfix.play.pacing import RealTimePacer
from vfix.play.session import PUSH_DIRECTIONS, FixtureSettings, PlaySession

__all__ = ["PlayApp", "PortInUse", "check_port", "import_viser", "serve"]

logger = logging.getLogger(__name__)

VIEW_RATE = 20.0
"""Scene/readout updates per second [Hz]."""

CHUNK = 0.005
"""Smallest chunk of control periods the loop simulates at once [s] (the hand's latency)."""

PLOT_EVERY = 4
"""Plots are redrawn every PLOT_EVERY-th view update (5 Hz)."""

FORCE_ARROW_SCALE = 0.005
"""Length of the operator-force arrow per newton [m/N] (20 N -> 10 cm)."""

TRACE_POINTS = 400
"""TCP trace length (points, one per view update)."""

COLORS = {
    "manifold": (60, 140, 230),
    "patch_feasible": (90, 200, 120),
    "boundary": (30, 30, 30),
    "edge": (230, 120, 30),
    "tcp": (220, 40, 40),
    "trace": (200, 60, 160),
    "force": (240, 170, 0),
    "hand": (40, 160, 80),
}


class PortInUse(ConfigurationError):
    """The requested TCP port is already taken on that address."""


def import_viser() -> Any:
    """``import viser`` or a :class:`MissingDependency` naming the extra."""
    try:
        import viser
    except ImportError as exc:  # pragma: no cover - the test extra installs it
        raise MissingDependency(
            "vfix play needs viser: pip install 'vfix[play]' (or pip install viser yourdfpy)"
        ) from exc
    return viser


def check_port(host: str, port: int) -> None:
    """Raise :class:`PortInUse` if ``host:port`` cannot be bound (port 0: any free port)."""
    if int(port) == 0:
        return
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, int(port)))
        except OSError as exc:
            if exc.errno in (errno.EADDRINUSE, errno.EACCES):
                raise PortInUse(
                    f"port {port} on {host} is already in use (another `vfix play`?); choose "
                    "another with --port N, or --port 0 for any free port",
                    name="port",
                    value=port,
                ) from None
            raise ConfigurationError(
                f"cannot listen on {host}:{port}: {exc.strerror}; check --host", name="host",
                value=host,
            ) from None  # fmt: skip


def _rgb(name: str) -> tuple[int, int, int]:
    return COLORS[name]


def _segments(points: np.ndarray) -> np.ndarray:
    """Polyline (N, 3) -> line segments (N − 1, 2, 3)."""
    P = np.asarray(points, dtype=np.float32)
    return np.stack([P[:-1], P[1:]], axis=1)


class PlayApp:
    """The playground server (live, or replay of a recorded log).

    Args:
        session: the live session (for replay: a session of the log's scenario, never run).
        host: address to listen on (default 127.0.0.1: this machine only).
        port: TCP port (0: any free port).
        replay: a :class:`~vfix.sim.log.SimLog` to scrub instead of running live.
        out_dir: where "record" writes its runs (``out_dir/<scenario>-<n>``).

    Raises:
        PortInUse: the port is taken.
        MissingDependency: viser is not installed.
    """

    def __init__(
        self,
        session: PlaySession,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        replay: Any = None,
        out_dir: str | Path = "out/play",
    ) -> None:
        viser = import_viser()
        check_port(host, port)
        self.session = session
        self.replay = replay
        self.out_dir = Path(out_dir)
        self.server = viser.ViserServer(host=host, port=int(port), verbose=False)
        if int(port) != 0 and self.server.get_port() != int(port):  # lost a race
            self.server.stop()
            raise PortInUse(
                f"port {port} on {host} is already in use; choose another with --port N",
                name="port",
                value=port,
            )
        self.host = host
        self.port = int(self.server.get_port())
        # software-rendered browsers (no GPU) stay responsive without shadows and without an
        # environment map (which would also be fetched from the network)
        self.server.scene.configure_environment_map(None)
        self.server.scene.configure_default_lights(True, cast_shadow=False)
        self.server.scene.set_up_direction("+z")
        p_tcp = session.readout().p_tcp
        self.server.initial_camera.look_at = tuple(float(x) for x in p_tcp)
        self.server.initial_camera.position = tuple(
            float(x) for x in p_tcp + np.array([0.8, -1.3, 0.6])
        )
        self._stop = threading.Event()
        self._paused = False
        self.pacer = RealTimePacer(session.dt)
        self._trace: deque[np.ndarray] = deque(maxlen=TRACE_POINTS)
        self._nodes: list[Any] = []
        self._shown_q: np.ndarray | None = None
        self._shown_tcp: np.ndarray | None = None
        self._urdf: Any = None
        self._frame_q: Any = None
        self.last_error = ""
        self.recordings: list[Path] = []
        self._replay_t = 0.0
        self._replay_playing = False
        self._series: dict[str, np.ndarray] | None = None
        self._build_scene()
        self._build_gui()
        self._threads: list[threading.Thread] = []

    # ------------------------------------------------------------------ lifecycle
    @property
    def url(self) -> str:
        """The address to open in a browser."""
        host = "localhost" if self.host in ("127.0.0.1", "::1", "localhost") else self.host
        return f"http://{host}:{self.port}"

    def start(self) -> None:
        """Start the loop and view threads (returns at once)."""
        if self.replay is None:
            self.session.advance(1)  # the first period (controller reset, first calls)
            self.pacer.restart()
        targets = [self._view_loop]
        targets.append(self._replay_loop if self.replay is not None else self._sim_loop)
        for target in targets:
            th = threading.Thread(target=target, daemon=True, name=f"vfix-play-{target.__name__}")
            th.start()
            self._threads.append(th)

    def stop(self) -> None:
        """Stop the threads and the server (idempotent)."""
        if self._stop.is_set():
            return
        self._stop.set()
        for th in self._threads:
            th.join(timeout=5.0)
        with contextlib.suppress(Exception):
            self.server.stop()

    # ------------------------------------------------------------------ scene
    def _clear_scene(self) -> None:
        # a parent goes first and takes its children along (the hand's ball, a surface's
        # border, the URDF's links): viser then warns about the children, harmlessly
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for node in self._nodes:
                with contextlib.suppress(Exception):
                    node.remove()
            self._nodes = []
            if self._urdf is not None:
                with contextlib.suppress(Exception):
                    self._urdf.remove()
                self._urdf = None

    def _build_scene(self) -> None:
        s, sc = self.session, self.server.scene
        self._clear_scene()
        self._shown_q = self._shown_tcp = None
        add = self._nodes.append
        add(sc.add_grid("/fixture/grid", width=3.0, height=3.0, cell_size=0.1, section_size=0.5))
        self._add_robot()
        if s.manifold is not None:
            self._add_manifold("/fixture/manifold", s.manifold, _rgb("manifold"))
        else:
            for i, patch in enumerate(s.region.patches):
                name = patch.name or f"patch{i}"
                self._add_manifold(f"/fixture/{name}", patch.surface, _rgb("patch_feasible"))
            for j, edge in enumerate(s.region.edges):
                pts = geo.curve_points(edge.curve, 160)
                mesh = geo.tube_mesh(pts, 0.003)
                add(sc.add_mesh_simple(
                    f"/fixture/edge{j}", mesh.vertices, mesh.faces, color=_rgb("edge"),
                ))  # fmt: skip
        r = s.readout()
        self._tcp = sc.add_icosphere("/live/tcp", 0.008, _rgb("tcp"), position=r.p_tcp)
        add(self._tcp)
        self._trace.clear()
        self._trace_node = sc.add_line_segments(
            "/live/trace", np.zeros((1, 2, 3), np.float32), _rgb("trace"), thickness=0.002
        )
        add(self._trace_node)
        self._force = sc.add_arrows(
            "/live/force", np.zeros((1, 2, 3), np.float32), _rgb("force"),
            shaft_radius=0.004, head_radius=0.01, head_length=0.02,
        )  # fmt: skip
        add(self._force)
        self._spring = sc.add_line_segments(
            "/live/spring", np.zeros((1, 2, 3), np.float32), _rgb("hand"), thickness=0.002
        )
        add(self._spring)
        if self.replay is None:
            self._hand = sc.add_transform_controls(
                "/hand", scale=0.15, disable_rotations=True, position=s.hand_target
            )
            add(self._hand)
            add(sc.add_icosphere("/hand/ball", 0.012, _rgb("hand")))

            @self._hand.on_update
            def _(_event: Any) -> None:
                self.session.set_hand_target(np.asarray(self._hand.position, dtype=float))
        else:
            self._hand = sc.add_icosphere("/hand", 0.012, _rgb("hand"), position=s.hand_target)
            add(self._hand)

    def _add_manifold(self, name: str, manifold: Any, color: tuple[int, int, int]) -> None:
        sc = self.server.scene
        if manifold.k == 1:
            mesh = geo.tube_mesh(geo.curve_points(manifold, 240), 0.004)
            self._nodes.append(sc.add_mesh_simple(name, mesh.vertices, mesh.faces, color=color))
            return
        mesh = geo.surface_mesh(manifold, 36)
        self._nodes.append(
            sc.add_mesh_simple(
                name, mesh.vertices, mesh.faces, color=color, opacity=0.45, side="double"
            )
        )
        for i, line in enumerate(geo.surface_boundary(manifold)):
            self._nodes.append(
                sc.add_line_segments(
                    f"{name}/border{i}", _segments(line), _rgb("boundary"), thickness=0.002
                )
            )

    def _add_robot(self) -> None:
        path = Path(self.session.robot.description_path)
        self._frame_q = None
        if path.suffix.lower() == ".urdf":
            try:
                from viser.extras import ViserUrdf

                self._urdf = ViserUrdf(self.server, path, root_node_name="/robot")
                self._urdf.update_cfg(self.session.joint_positions())
                return
            except Exception as exc:  # yourdfpy missing or the URDF has no visuals it reads
                logger.info("drawing the robot from its Pinocchio frames (%s)", exc)
        self._frame_q = self.session.joint_positions()
        self._robot_lines = self.server.scene.add_line_segments(
            "/robot/links", _segments(self._joint_points(self._frame_q)), (120, 120, 120),
            thickness=0.03,
        )  # fmt: skip
        self._nodes.append(self._robot_lines)

    def _joint_points(self, q: np.ndarray) -> np.ndarray:
        """Joint origins of the robot's Pinocchio model and the TCP (world, (n + 1, 3))."""
        import pinocchio as pin

        robot = self.session.robot
        model = robot.model
        data = model.createData()
        pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
        pts = [np.asarray(data.oMi[i].translation) for i in range(model.njoints)]
        pts.append(np.asarray(robot.fk(q)[0]))
        return np.asarray(pts, dtype=float)

    def _show_robot(self, q: np.ndarray) -> None:
        q = np.asarray(q, dtype=float)
        if self._shown_q is not None and np.max(np.abs(q - self._shown_q)) < 1e-4:
            return  # unchanged: spare the browser (and the server) the messages
        self._shown_q = q.copy()
        if self._urdf is not None:
            self._urdf.update_cfg(q)
        elif self._frame_q is not None:
            self._robot_lines.points = _segments(self._joint_points(q))

    # ------------------------------------------------------------------ GUI
    def _build_gui(self) -> None:
        gui = self.server.gui
        s = self.session
        self._status = gui.add_markdown("starting…")
        if self.replay is not None:
            dur = float(self.replay.t[-1] - self.replay.t[0]) if len(self.replay) else 0.0
            with gui.add_folder("Replay"):
                self._scrub = gui.add_slider(
                    "time [s]", min=0.0, max=max(dur, 1e-3), step=0.01, initial_value=0.0
                )
                self._play_btn = gui.add_button("Play")

                @self._scrub.on_update
                def _(_e: Any) -> None:
                    self._replay_t = float(self._scrub.value)

                @self._play_btn.on_click
                def _(_e: Any) -> None:
                    self._replay_playing = not self._replay_playing
                    self._play_btn.label = "Pause" if self._replay_playing else "Play"

        with gui.add_folder("Plots"):
            t0 = np.zeros(2)
            ax = {"stroke": "#888", "grid": {"stroke": "#eee"}}
            sc = {"x": {"time": False}}  # simulated seconds, not dates
            self._plot_eta = gui.add_uplot(
                (t0, t0), ({"label": "t [s]"}, {"label": "η1 [m]", "stroke": "#1f77b4"}),
                title="η (along)", aspect=2.2, axes=(ax, ax), scales=sc,
            )  # fmt: skip
            self._plot_xi = gui.add_uplot(
                (t0, t0, t0, t0),
                (
                    {"label": "t [s]"},
                    {"label": "ξ [mm]", "stroke": "#d62728", "width": 2},
                    {"label": "+bound", "stroke": "#999", "dash": (6, 4)},
                    {"label": "−bound", "stroke": "#999", "dash": (6, 4)},
                ),
                title="ξ (across) and the fixture's bound", aspect=2.2, axes=(ax, ax), scales=sc,
            )  # fmt: skip
            self._plot_force = gui.add_uplot(
                (t0, t0, t0),
                (
                    {"label": "t [s]"},
                    {"label": "along [N]", "stroke": "#2ca02c"},
                    {"label": "across [N]", "stroke": "#ff7f0e"},
                ),
                title="operator force", aspect=2.2, axes=(ax, ax), scales=sc,
            )  # fmt: skip
            names = ", ".join(f"{i} {n}" for i, n in enumerate(s.mode_names))
            self._plot_mode = gui.add_uplot(
                (t0, t0), ({"label": "t [s]"}, {"label": "mode", "stroke": "#9467bd"}),
                title=f"controller mode ({names})", aspect=3.0, axes=(ax, ax), scales=sc,
            )  # fmt: skip
        if self.replay is None:
            self._build_live_gui()

    def _build_live_gui(self) -> None:
        from vfix.scenarios import builtin_scenario_names

        gui, s = self.server.gui, self.session
        with gui.add_folder("Run"):
            self._pause_btn = gui.add_button("Pause")
            reset_btn = gui.add_button("Reset")
            self._record_btn = gui.add_button("Record")
            self._record_info = gui.add_markdown("")

        @self._pause_btn.on_click
        def _(_e: Any) -> None:
            self._paused = not self._paused
            if self._paused:
                self.pacer.pause()
            else:
                self.pacer.resume()
            self._pause_btn.label = "Resume" if self._paused else "Pause"

        @reset_btn.on_click
        def _(_e: Any) -> None:
            self._restart(lambda: self.session.reset())

        @self._record_btn.on_click
        def _(_e: Any) -> None:
            self.toggle_recording()

        with gui.add_folder("Hand and push"):
            grip = gui.add_checkbox("hand holds the tool", initial_value=True)
            to_tool = gui.add_button("Hand to the tool")
            self._push_force = gui.add_number("push force [N]", initial_value=20.0, step=1.0)
            self._push_time = gui.add_number(
                "push duration [s]", initial_value=1.5, min=0.5, max=10.0, step=0.1
            )
            self._push_buttons = {}
            for d in PUSH_DIRECTIONS:
                self._push_buttons[d] = btn = gui.add_button(f"Push {d}")
                btn.on_click(lambda _e, d=d: self.push(d))

        @grip.on_update
        def _(_e: Any) -> None:
            self.session.set_gripping(bool(grip.value))

        @to_tool.on_click
        def _(_e: Any) -> None:
            p = self.session.readout().p_tcp
            self._hand.position = tuple(float(x) for x in p)
            self.session.set_hand_target(p)

        with gui.add_folder("Fixture", expand_by_default=False):
            names = builtin_scenario_names()
            initial = s.source.name if s.source.name in names else names[0]
            self._scenario_dd = gui.add_dropdown("scenario", names, initial_value=initial)
            self._scenario_file = gui.add_text("or a scenario file", initial_value="")
            load_btn = gui.add_button("Load")
            guidance = s.kind == "guidance"
            self._level_dd = gui.add_dropdown(
                "level", ("hard", "soft"), initial_value=s.level, disabled=not guidance
            )
            self._law_dd = gui.add_dropdown(
                "law", ("dynamic", "kinematic"), initial_value=s.law, disabled=not guidance
            )
            imp = self._impedance()
            k_perp = s.fixture_stiffness if math.isfinite(s.fixture_stiffness) else 5000.0
            self._sliders = {
                "normal_stiffness": gui.add_slider(
                    "k⊥ [N/m]", min=500.0, max=20000.0, step=100.0, initial_value=k_perp,
                    disabled=not guidance,
                ),
                "normal_damping": gui.add_slider(
                    "d⊥ [N s/m]", min=10.0, max=600.0, step=5.0, initial_value=imp[0]
                ),
                "tangential_damping": gui.add_slider(
                    "d∥ [N s/m]", min=5.0, max=400.0, step=5.0, initial_value=imp[1]
                ),
                "tangential_mass": gui.add_slider(
                    "m∥ [kg]", min=0.5, max=20.0, step=0.5, initial_value=imp[2]
                ),
                "bandwidth_eta": gui.add_slider(
                    "ω_η [rad/s]", min=2.0, max=60.0, step=1.0, initial_value=imp[3]
                ),
                "bandwidth_xi": gui.add_slider(
                    "ω_ξ [rad/s]", min=2.0, max=60.0, step=1.0, initial_value=imp[4]
                ),
            }  # fmt: skip
            apply_btn = gui.add_button("Apply (restarts)")

        @load_btn.on_click
        def _(_e: Any) -> None:
            self.load(self._scenario_file.value.strip() or self._scenario_dd.value)

        @apply_btn.on_click
        def _(_e: Any) -> None:
            self.apply(
                FixtureSettings(
                    level=self._level_dd.value if self.session.kind == "guidance" else None,
                    law=self._law_dd.value if self.session.kind == "guidance" else None,
                    **{k: float(v.value) for k, v in self._sliders.items()},
                )
            )

    def _impedance(self) -> tuple[float, float, float, float, float]:
        """(d⊥, d∥, m∥, ω_η, ω_ξ) of the current controller, for the sliders' start values."""
        imp = getattr(self.session.bare_controller, "impedance", None)
        gains = getattr(self.session.bare_controller, "gains", None)
        d_n = float(getattr(getattr(imp, "normal", None), "d", 150.0))
        d_t = float(getattr(getattr(imp, "tangential", None), "d", 90.0))
        m_t = float(getattr(getattr(imp, "tangential", None), "m", 3.0))
        w = []
        for key, default in (("a_eta", 17.0), ("a_xi", 26.0)):
            a = getattr(gains, key, None)
            if a is None:
                w.append(default)
            elif np.ndim(a) == 0:
                w.append(float(a))
            else:
                w.append(float(np.asarray(a, dtype=float)[-1]) / 3.0)  # a2 = 3ω
        return d_n, d_t, m_t, min(max(w[0], 2.0), 60.0), min(max(w[1], 2.0), 60.0)

    def load(self, scenario: str) -> bool:
        """Switch to another scenario (name or file), as the "Load" button does. Returns False
        (and shows the loader's message) if it cannot be loaded; the old one keeps running."""
        return self._restart(lambda: self._switch(scenario))

    def apply(self, settings: FixtureSettings) -> bool:
        """Rebuild the scenario with new fixture settings, as the "Apply" button does.
        Returns False (and shows the builder's message) if they are invalid."""
        return self._restart(lambda: self.session.configure(settings))

    def _switch(self, name: str) -> None:
        session = PlaySession(name, seed=self.session.seed)  # raises before anything changes
        self.session = session
        self.pacer = RealTimePacer(self.session.dt)
        self.server.gui.reset()
        self._build_gui()
        self._build_scene()

    def _restart(self, action: Any) -> bool:
        """Run a rebuild (reset, new settings, new scenario); report errors in the panel."""
        with self.session._lock:
            try:
                action()
            except VfixError as exc:
                self._error(str(exc))
                return False
            self.last_error = ""
            self.pacer.restart()
            if self._paused:
                self.pacer.pause()
            self._trace.clear()
            if self.replay is None:
                self._hand.position = tuple(float(x) for x in self.session.hand_target)
                self.session.advance(1)
                self.pacer.restart()
        return True

    def _error(self, message: str) -> None:
        self.last_error = message
        logger.warning("%s", message)
        for client in self.server.get_clients().values():
            with contextlib.suppress(Exception):
                client.add_notification("vfix", message, color="red")

    # ------------------------------------------------------------------ actions
    def push(self, direction: str) -> None:
        """Start a scripted push along ``direction`` with the panel's force and duration."""
        try:
            self.session.push(
                direction, float(self._push_force.value), duration=float(self._push_time.value)
            )
        except VfixError as exc:
            self._error(str(exc))

    def move_hand(self, p: Any) -> None:
        """Move the hand handle (and so the hand target) to p (3,) [m], as a drag does."""
        target = np.asarray(p, dtype=float).reshape(3)
        self._hand.position = tuple(float(x) for x in target)
        self.session.set_hand_target(target)

    def toggle_recording(self) -> Path | None:
        """Start recording, or stop and write ``log.npz``/``metrics.json``; returns the path
        written (None when a recording starts)."""
        s = self.session
        if not s.recording:
            s.start_recording()
            self._record_btn.label = "Stop and save"
            self._record_info.content = "recording…"
            return None
        n = len(self.recordings) + 1
        out = self.out_dir / f"{s.scenario.name}-{n}"
        while out.exists():
            n += 1
            out = self.out_dir / f"{s.scenario.name}-{n}"
        try:
            path = s.stop_recording(out)
        except VfixError as exc:
            self._error(str(exc))
            self._record_btn.label = "Record"
            return None
        self.recordings.append(path)
        self._record_btn.label = "Record"
        self._record_info.content = f"saved `{path}` (and metrics.json)"
        return path

    # ------------------------------------------------------------------ threads
    def _sim_loop(self) -> None:
        dt = self.session.dt
        min_chunk = max(1, round(CHUNK / dt))
        while not self._stop.is_set():
            pacer = self.pacer
            n = pacer.due()
            if n < min_chunk:
                time.sleep(max(pacer.seconds_until_due(min_chunk - n), 0.0005))
                continue
            try:
                self.session.advance(n)
            except VfixError as exc:
                self._error(f"simulation stopped: {exc} (press Reset)")
                self._paused = True
                pacer.pause()
                continue
            if pacer is self.pacer:
                pacer.done(n)

    def _replay_loop(self) -> None:
        last = time.perf_counter()
        while not self._stop.is_set():
            time.sleep(1.0 / VIEW_RATE)
            now = time.perf_counter()
            if self._replay_playing:
                t = self._replay_t + (now - last)
                if t >= float(self._scrub.max):
                    t = 0.0
                self._replay_t = t
                self._scrub.value = round(t, 2)
            last = now

    def _view_loop(self) -> None:
        k = 0
        while not self._stop.is_set():
            time.sleep(1.0 / VIEW_RATE)
            try:
                if self.replay is None:
                    self._view_live(k % PLOT_EVERY == 0)
                else:
                    self._view_replay(k % PLOT_EVERY == 0)
            except Exception:  # never let a drawing hiccup end the view thread
                logger.exception("view update failed")
            k += 1

    def _show_tcp(self, p: np.ndarray, f: np.ndarray, hand: np.ndarray) -> None:
        shown = np.concatenate([p, FORCE_ARROW_SCALE * f, hand])
        if self._shown_tcp is not None and np.max(np.abs(shown - self._shown_tcp)) < 2e-4:
            return  # nothing moved by more than 0.2 mm
        self._shown_tcp = shown
        self._tcp.position = tuple(float(x) for x in p)
        if not self._trace or np.linalg.norm(self._trace[-1] - p) > 5e-4:
            self._trace.append(np.asarray(p, dtype=np.float32))
            if len(self._trace) >= 2:
                self._trace_node.points = _segments(np.asarray(self._trace))
        tip = p + FORCE_ARROW_SCALE * f
        self._force.points = np.asarray([[p, tip]], dtype=np.float32)
        self._spring.points = np.asarray([[p, hand]], dtype=np.float32)

    def _view_live(self, plots: bool) -> None:
        s = self.session
        r = s.readout()
        self._show_robot(s.joint_positions())
        self._show_tcp(r.p_tcp, r.force, s.hand_target if s.gripping else r.p_tcp)
        self._status.content = self._status_text(r, s)
        if plots:
            self._show_plots(s.history.arrays(), r)

    def _status_text(self, r: Any, s: PlaySession) -> str:
        xi_label = "signed distance" if s.region is not None else "deviation |ξ|"
        lines = [
            f"**{s.scenario.name}** — {s.level} {s.law}"
            + (" (paused)" if self._paused else ""),
            f"t = {r.t:.2f} s · real-time factor **{self.pacer.realtime_factor:.2f}** · "
            f"missed periods **{self.pacer.missed}**",
            f"{xi_label} = **{1e3 * r.deviation:.3f} mm**"
            + (f" · predicted τ⊥/k⊥ = {1e3 * r.predicted:.3f} mm" if math.isfinite(r.predicted)
               else "")
            + (f" · bound {1e3 * r.bound:.2f} mm" if math.isfinite(r.bound) else ""),
            f"operator force along {r.force_along:.1f} N · across {r.force_across:.1f} N"
            + (" · pushing" if r.pushing else ""),
            f"mode: {r.mode_name}",
        ]  # fmt: skip
        if self.last_error:
            lines.append(f"⚠ {self.last_error}")
        return "  \n".join(lines)

    def _show_plots(self, h: dict[str, np.ndarray], r: Any) -> None:
        t = h["t"]
        if len(t) < 2:
            return
        xi = 1e3 * h["xi"]
        if math.isfinite(r.bound):
            hi = np.full_like(t, 1e3 * r.bound)
            lo = -hi if self.session.region is None else np.zeros_like(t) - 1e3 * r.bound
        else:  # soft: the predicted |ξ| = |τ⊥|/k⊥ along the history
            k = self.session.fixture_stiffness
            hi = 1e3 * np.abs(h["force_across"]) / k
            lo = -hi
        self._plot_eta.data = (t, h["eta"])
        self._plot_xi.data = (t, xi, hi, lo)
        self._plot_force.data = (t, h["force_along"], h["force_across"])
        self._plot_mode.data = (t, h["mode"])

    # ------------------------------------------------------------------ replay
    def _replay_series(self) -> dict[str, np.ndarray]:
        if self._series is None:
            self._series = self.session.series(self.replay)
        return self._series

    def _view_replay(self, plots: bool) -> None:
        log, series = self.replay, self._replay_series()
        t_abs = float(log.t[0]) + self._replay_t
        i = int(np.clip(np.searchsorted(log.t, t_abs), 0, len(log) - 1))
        j = int(np.clip(np.searchsorted(series["t"], t_abs), 0, len(series["t"]) - 1))
        self._show_robot(np.asarray(log.q[i], dtype=float))
        p = np.asarray(log.p_tcp[i], dtype=float)
        f = np.asarray(log.wrench_true[i, :3], dtype=float)
        self._show_tcp(p, f, p)
        r = self.session.readout_of(log, i)
        lines = self._status_text(r, self.session).split("  \n")
        lines[1] = f"replay: t = {r.t:.2f} s of {float(log.t[-1]):.2f} s ({len(log)} samples)"
        self._status.content = "  \n".join(lines)
        if plots:
            window = self.session.history.seconds
            sel = (series["t"] <= series["t"][j]) & (series["t"] >= series["t"][j] - window)
            self._show_plots({k: v[sel] for k, v in series.items()}, r)


def serve(
    scenario: str | Path | None = None,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    log: str | Path | None = None,
    out_dir: str | Path = "out/play",
    seed: int | None = None,
    block: bool = True,
) -> PlayApp | None:
    """Start the playground; with ``block`` print the URL and run until Ctrl-C.

    Args:
        scenario: built-in name or scenario file (default ``paper-ex1``; for a replay, the
            scenario the log names in its metadata or in the ``metrics.json`` beside it).
        host: listen address (default 127.0.0.1: reachable from this machine only).
        port: TCP port (0: any free one).
        log: a ``log.npz`` (or its directory) to replay instead of running live.
        out_dir: where recordings go.
        seed: the scenario's random seed override.
        block: wait for Ctrl-C (the command line); False returns the started app.

    Returns:
        The app (stopped, when ``block``); None if Ctrl-C came before it was created.

    Raises:
        ScenarioError: the scenario does not exist or is invalid.
        PortInUse: the port is taken.
        ConfigurationError: the log cannot be read.
    """
    import_viser()
    app: PlayApp | None = None
    try:  # Ctrl-C at any point (also while the scenario builds) ends cleanly
        replay = None
        if log is not None:
            from vfix.sim.log import SimLog

            replay = SimLog.load(log)
            if scenario is None:
                scenario = _scenario_of_log(Path(log), replay)
        session = PlaySession(scenario or "paper-ex1", seed=seed)
        app = PlayApp(session, host=host, port=port, replay=replay, out_dir=out_dir)
        app.start()
        if not block:
            return app
        print(f"vfix play: {session.scenario.name} at {app.url}  (Ctrl-C to stop)", flush=True)
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        print("\nvfix play: stopping", flush=True)
    finally:
        if app is not None and block:
            app.stop()
    return app


def _scenario_of_log(path: Path, log: Any) -> str:
    """The scenario a log came from: its metadata (``vfix play``) or the ``metrics.json`` next
    to it (``vfix run``)."""
    import json

    for key in ("scenario_file", "scenario"):
        value = log.meta.get(key)
        if value and (key == "scenario" or Path(value).is_file()):
            return str(value)
    base = path if path.is_dir() else path.parent
    metrics = base / "metrics.json"
    if metrics.is_file():
        with contextlib.suppress(ValueError, OSError):
            name = json.loads(metrics.read_text()).get("scenario")
            if name:
                return str(name)
    raise ConfigurationError(
        f"{path}: the log does not name its scenario (no meta 'scenario', no metrics.json "
        "beside it); pass it: vfix play SCENARIO --log LOG",
        name="log",
        value=str(path),
    )

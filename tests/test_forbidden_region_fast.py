"""Forbidden-region controller's fast paths against its general ones.

The controller's compiled front end (forward kinematics, sensor wrench, force filter), its flat
``telemetry_into`` and ``step_sensor``, and the patch query's direct warm projection must give
what the general paths give: the same state sequence, commands to round-off, every telemetry
value bitwise, on closed loops that visit faces, edges and vertices (static and moving)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

# the closed loops of the state-machine tests (pytest puts tests/ on sys.path)
from test_forbidden_region import CORNER, DT, SIGMA_R, _corner_push_operator
from vfix.control.controller import fill_telemetry_row
from vfix.errors import ConfigurationError
from vfix.fixtures.forbidden_region import ForbiddenRegionController
from vfix.fixtures.patch_query import PatchQuery
from vfix.fixtures.region import ForbiddenRegion, Patch, Translation
from vfix.geometry import BSplineSurface, Paraboloid, Sphere
from vfix.robot import Robot
from vfix.sim.operator import CompositeOperator, HandOperator, ScriptedPush


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


class ProxyRobot:
    """Not a vfix Robot: the controller takes its general (Python, Pinocchio) path."""

    def __init__(self, inner: Robot) -> None:
        self._inner = inner

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def _corner_operator() -> CompositeOperator:
    """test_forbidden_region's corner pushes (a face, an edge, the vertex), then a pull off
    the corner (a release)."""
    pushes = _corner_push_operator().operators
    return CompositeOperator([*pushes, ScriptedPush(2.3, 0.3, [1.0, 1.0, 1.0], 60.0, ramp=0.05)])


def _lockstep(robot: Robot, region: ForbiddenRegion, operator: Any, start: Any, duration: float):
    """Three controllers on one exact kinematic plant (q_{k+1} = q_k + T_s q̇_ref of the
    first): the fast path fed the world wrench, the fast path fed the sensor reading through
    ``step_sensor``, and the general path (proxy robot). Per sample: the commands, the modes,
    and the fast controller's telemetry row both ways. Returns the arrays."""
    fast = ForbiddenRegionController(robot, region, orientation_reference=SIGMA_R)
    sens = ForbiddenRegionController(robot, region, orientation_reference=SIGMA_R)
    slow = ForbiddenRegionController(ProxyRobot(robot), region, orientation_reference=SIGMA_R)
    assert fast._kbuf is not None and sens._kbuf is not None and slow._kbuf is None
    q = robot.inverse_kinematics(np.asarray(start, dtype=float), SIGMA_R)
    dq = np.zeros(6)
    for c in (fast, sens, slow):
        c.reset(q, dq, 0.0)
    operator.reset()
    spec = fast.telemetry_spec()
    n_row = sum(math.prod(s) for _k, s, _c in spec)
    n = round(duration / DT)
    out = {k: [] for k in ("u_fast", "u_sens", "u_slow", "m_fast", "m_sens", "m_slow")}
    rows_fast, rows_dict = np.empty((n, n_row)), np.empty((n, n_row))
    zero3 = np.zeros(3)
    for k in range(n):
        t = k * DT
        rs = robot.compute(q, dq)
        w = operator.wrench(t, rs.p, rs.R, rs.J[:3] @ dq, zero3)
        w_s = robot.wrench_world_tcp_to_sensor(q, w)
        u = fast.step(q, dq, w, t)
        out["u_fast"].append(u.copy())
        out["u_sens"].append(sens.step_sensor(q, dq, w_s, t).copy())
        out["u_slow"].append(slow.step(q, dq, w, t).copy())
        for name, c in (("fast", fast), ("sens", sens), ("slow", slow)):
            out[f"m_{name}"].append(c.mode)
        np.testing.assert_allclose(sens.last_wrench, w, rtol=0, atol=1e-11)
        np.testing.assert_array_equal(fast.last_wrench, w)
        rows_fast[k] = np.nan
        fast.telemetry_into(rows_fast[k])
        fill_telemetry_row(fast.telemetry(), spec, rows_dict[k])
        q = q + DT * u
        dq = u
    res = {k: np.array(v) for k, v in out.items()}
    res["rows_fast"], res["rows_dict"], res["names"] = rows_fast, rows_dict, fast.mode_names
    assert fast.telemetry_spec() is spec  # the layout is fixed from reset to reset
    return res


def _check(res: dict[str, Any], must_visit: set[str]) -> None:
    names = {res["names"][m] for m in res["m_fast"]}
    assert must_visit <= names, names
    np.testing.assert_array_equal(res["m_sens"], res["m_fast"])
    np.testing.assert_array_equal(res["m_slow"], res["m_fast"])
    np.testing.assert_allclose(res["u_sens"], res["u_fast"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res["u_slow"], res["u_fast"], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(res["rows_fast"], res["rows_dict"])  # NaN == NaN here


def test_fast_paths_equal_the_general_ones_through_face_edge_vertex_and_release(robot) -> None:
    res = _lockstep(
        robot, ForbiddenRegion.box_corner(CORNER), _corner_operator(), CORNER + 0.06, 2.7
    )
    _check(res, {"FREE", "SURFACE:x", "EDGE:x|z", "VERTEX:x|y|z"})
    # the loop moved: a fast path that returned the wrong thing everywhere would fail above
    assert np.abs(res["u_fast"]).max() > 1e-2


def test_fast_paths_equal_the_general_ones_on_a_moving_region(robot) -> None:
    """A sphere sweeping through the held tool: the moving laws (wrapped coordinates, velocity
    feed-forward) go through the proxy in both controllers."""
    ball = Patch(Sphere([1.15, 0.0, 0.95], 0.05), +1, "ball", motion=Translation([-0.08, 0, 0]))
    start = np.array([1.0, 0.01, 0.95])
    hold = HandOperator(200.0, 10.0, start, max_force=100.0)
    res = _lockstep(robot, ForbiddenRegion([ball]), hold, start, 1.8)
    _check(res, {"FREE", "SURFACE:ball"})


def test_telemetry_into_rejects_a_wrong_row_naming_the_shape(robot) -> None:
    ctl = ForbiddenRegionController(
        robot, ForbiddenRegion.box_corner(CORNER), orientation_reference=SIGMA_R
    )
    q = robot.inverse_kinematics(CORNER + 0.03, SIGMA_R)
    ctl.reset(q, np.zeros(6))
    ctl.step(q, np.zeros(6), np.zeros(6), 0.0)
    n = sum(math.prod(s) for _k, s, _c in ctl.telemetry_spec())
    with pytest.raises(ConfigurationError, match=r"shape"):
        ctl.telemetry_into(np.empty(n + 1))
    with pytest.raises(ConfigurationError, match="wrench_sensor"):
        ctl.step_sensor(q, np.zeros(6), np.zeros(5), 0.0)


# ============================================================ direct warm projection
def _bspline() -> BSplineSurface:
    u = np.linspace(-0.1, 0.1, 5)
    X, Y = np.meshgrid(u, u, indexing="ij")
    Z = 0.9 + 0.4 * X**2 - 0.3 * X * Y + 0.2 * Y**3
    return BSplineSurface(np.stack([0.95 + X, Y, Z], axis=-1))


def test_direct_warm_projection_equals_surface_closest_point(robot) -> None:
    patches = [Patch(Paraboloid.paper(), +1, "bowl"), Patch(_bspline(), -1, "sheet")]
    fast = PatchQuery(patches, 0.05)
    slow = PatchQuery(patches, 0.05)
    assert all(k is not None for k in fast._kits)  # both are kernel-backed surfaces
    slow._kits = [None] * slow.M
    rng = np.random.default_rng(7)
    y = np.array([0.97, 0.0, 0.93])
    with pytest.raises(ConfigurationError, match="before reset"):
        slow.update(y, 0.0)
    fast.reset(y, 0.0)
    slow.reset(y, 0.0)
    seen_near = 0
    for k in range(600):
        y = y + 2e-3 * rng.standard_normal(3)
        y[:2] = np.clip(y[:2], [0.93, -0.06], [1.02, 0.06])
        y[2] = np.clip(y[2], 0.88, 0.95)
        a = fast.update(y, k * DT)
        b = slow.update(y, k * DT)
        assert sorted(a) == sorted(b)
        seen_near += len(fast.near)
        for name in ("theta", "dist", "xi", "sxi", "normal", "point", "lower"):
            np.testing.assert_allclose(
                getattr(fast, name), getattr(slow, name), rtol=0, atol=1e-12, err_msg=name
            )
        np.testing.assert_array_equal(fast.valid, slow.valid)
    assert seen_near > 600  # the walk kept patches near: the warm path was exercised


def test_strided_inputs_give_the_same_commands_and_rows_as_contiguous_ones(robot) -> None:
    """q, q̇ and the wrench as views with strides (not C-contiguous) take the dispatcher's
    path of the front end instead of its compiled entry: same commands, same telemetry."""
    region = ForbiddenRegion.box_corner(CORNER)
    ctls = [ForbiddenRegionController(robot, region, orientation_reference=SIGMA_R) for _ in "ab"]
    q = robot.inverse_kinematics(CORNER + np.array([0.03, 0.03, 0.001]), SIGMA_R)
    for c in ctls:
        c.reset(q, np.zeros(6))
    n = sum(math.prod(s) for _k, s, _c in ctls[0].telemetry_spec())
    rows = [np.empty(n), np.empty(2 * n)[::2]]
    w = np.array([1.0, 0.5, -15.0, 0.0, 0.0, 0.0])
    dq = np.zeros(6)
    modes = set()
    for k in range(300):
        wk = w * (1.0 + 0.5 * math.sin(0.02 * k))
        wide = np.zeros((3, 12))
        wide[0, ::2], wide[1, ::2], wide[2, ::2] = q, dq, wk
        a = ctls[0].step(q.copy(), dq.copy(), wk.copy(), k * DT)
        b = ctls[1].step(wide[0, ::2], wide[1, ::2], wide[2, ::2], k * DT)
        np.testing.assert_array_equal(a, b)
        for c, row in zip(ctls, rows, strict=True):
            c.telemetry_into(row)
        np.testing.assert_array_equal(rows[0], rows[1])
        modes.add(ctls[0].mode_name)
        dq = a
        q = q + DT * a
    assert any(m != "FREE" for m in modes)  # the contact path was exercised

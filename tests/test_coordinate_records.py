"""The manifold coordinates' named records: one kernel behind the Python API and the controllers.

Properties: the path and surface sample records have the fields of ``ManifoldState`` with the
shapes of (37)–(38) and (7)–(13) for any joint count n, the same names for the common fields;
``PathCoordinates.update`` / ``SurfaceCoordinates.update`` return views of the record their
kernel wrote, and calling that kernel directly on a copy of the state gives the same values
bit for bit (the API is the kernel, not a twin); the controller's workspace holds the
coordinates record of its manifold and the fused sample writes it; the compiled steps are
specialized only for plain C arrays (no second compile for the fields of a record); the
result codes are IntEnums whose values the kernels use.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import types

from vfix.control import KinematicPFC, KinematicSFC
from vfix.control.manifold_state import ManifoldState
from vfix.control.path_coordinates import PathCoordinates
from vfix.control.surface_coordinates import SurfaceCoordinates
from vfix.geometry import Circle, CubicSplineCurve, Paraboloid
from vfix.geometry import _curve_kernels as ck
from vfix.geometry import _surface_kernels as skern
from vfix.robot import Robot

DT = 1e-3
ARRAY_FIELDS = ManifoldState._fields[:-1]


def _inputs(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    J = np.ascontiguousarray(rng.normal(size=(6, n)))
    return 0.05 * rng.normal(size=6), 0.1 * rng.normal(size=6), J


@pytest.mark.parametrize("n", [6, 7])
def test_sample_records_have_the_manifold_state_fields_with_their_shapes(n: int) -> None:
    path, surf = ck.path_sample_dtype(n), skern.surface_sample_dtype(n)
    for dtype, k in ((path, 1), (surf, 2)):
        names = set(dtype.names)
        assert set(ARRAY_FIELDS) <= names
        assert {"feasible", "status", "margin", "dmap"} <= names
        shapes = {name: dtype.fields[name][0].shape for name in dtype.names}
        assert shapes["theta"] == shapes["eta"] == shapes["beta"] == (k,)
        assert shapes["xi"] == (3 - k,)
        assert shapes["margin"] == (2 * k,)
        assert shapes["dmap"] == (k, k)
        assert shapes["point"] == (3,)
        assert shapes["frame"] == shapes["E"] == (3, 3)
        assert shapes["y_hat_dot"] == shapes["Jdot_hat_qdot"] == (6,)
        assert shapes["J_hat"] == (6, n)
        assert all(dtype.fields[f][0].base == np.float64 for f in dtype.names)
    assert path.fields["h"][0].shape == ()


def test_result_codes_are_enums_with_the_kernels_values() -> None:
    assert [int(s) for s in ck.CurveStatus] == [
        ck.STATUS_OK,
        ck.STATUS_ENDPOINT,
        ck.STATUS_NOT_CONVERGED,
        ck.STATUS_DEGENERATE,
        ck.STATUS_NONFINITE,
    ]
    assert (ck.ERR_NONE, ck.ERR_INFEASIBLE, ck.ERR_P) == (
        ck.PathError.NONE,
        ck.PathError.INFEASIBLE,
        ck.PathError.P,
    )
    assert [int(s) for s in skern.SurfaceStatus] == [
        skern.OK,
        skern.INFEASIBLE,
        skern.PINNED,
        skern.NOT_CONVERGED,
        skern.NONFINITE,
    ]


@pytest.mark.parametrize("n", [6, 7])
@pytest.mark.parametrize(
    "curve",
    [
        Circle([0.83, 0.0, 0.9], 0.15),
        CubicSplineCurve(np.array([[0.9, -0.1, 1.0], [1.0, 0.0, 0.95], [1.05, 0.1, 1.05]])),
    ],
    ids=["circle", "spline"],
)
def test_path_api_returns_views_of_the_record_its_kernel_writes(curve, n: int) -> None:
    ydot, jdq, J = _inputs(n)
    pc = PathCoordinates(curve, DT)
    lo, hi = curve.domain[0]
    p0 = curve.point_at(lo + 0.4 * (hi - lo)) + np.array([0.0, 0.004, -0.003])
    pc.update(p0, ydot, J, jdq)  # warm
    p = p0 + 2e-4
    st = pc._st.copy()
    ms = pc.update(p, ydot, J, jdq)
    out = pc._last
    assert out.dtype == ck.path_sample_dtype(n)
    for name in ARRAY_FIELDS:
        assert np.shares_memory(getattr(ms, name), out[name])
        np.testing.assert_array_equal(getattr(ms, name), out[name][0])
    assert ms.feasible == bool(out["feasible"][0])
    # the kernel itself, on a copy of the state before the update: the same sample
    again = np.zeros(1, ck.path_sample_dtype(n))
    c = pc.curve
    err = ck.k_path_step(c._meta, c._data, st, p, ydot, jdq, J, again)
    assert err == (ck.ERR_NONE if ms.feasible else ck.ERR_INFEASIBLE)
    for name in again.dtype.names:
        np.testing.assert_array_equal(again[name], out[name])
    np.testing.assert_array_equal(st, pc._st)
    assert float(again["eta"][0, 0]) == pc.eta
    # η (37) is the arc length plus the offset, θ* the state's
    assert float(again["eta"][0, 0]) == float(st["arc"][0] + st["offset"][0])
    assert float(again["theta"][0, 0]) == pc.theta


@pytest.mark.parametrize("n", [6, 7])
def test_surface_api_returns_views_of_the_record_its_kernel_writes(n: int) -> None:
    ydot, jdq, J = _inputs(n, 1)
    srf = Paraboloid.paper()
    sc = SurfaceCoordinates(srf, DT)
    p0 = srf.point_at(np.array([0.02, -0.01])) + np.array([0.0, 0.0, 0.003])
    sc.update(p0, ydot, J, jdq)  # cold start, then warm
    p = p0 + 1e-4
    st = sc._st.copy()
    out = np.zeros(1, skern.surface_sample_dtype(n))
    feasible = sc._update_into(p, ydot, J, jdq, out)
    assert feasible == bool(out["feasible"][0]) == (int(out["status"][0]) == skern.OK)
    again = np.zeros_like(out)
    code = skern.k_surface_step(srf._prm, srf._kind, st, p, ydot, jdq, J, again)
    assert code == int(out["status"][0])
    for name in out.dtype.names:
        np.testing.assert_array_equal(again[name], out[name])
    np.testing.assert_array_equal(st, sc._st)
    # η returned is the state's η_k; the state holds η_{k+1} = η_k + T_s η̇ (7)
    np.testing.assert_array_equal(sc._st["eta"][0], out["eta"][0] + DT * out["y_hat_dot"][0, :2])
    ms = sc.update(p + 1e-4, ydot, J, jdq)
    assert isinstance(ms, ManifoldState) and ms.J_hat.shape == (6, n)


def _c_arrays_only(dispatcher) -> bool:
    """Every signature compiled in this process takes plain C arrays (no numba nested arrays
    of a record, no 'A' layout). With a warm on-disk cache nothing compiles and the check is
    empty; on a fresh cache (CI) the Python API and the fused kernel both compile here."""
    for sig in dispatcher.signatures:
        for t in sig:
            if isinstance(t, types.NestedArray):
                return False
            if isinstance(t, types.Array) and not isinstance(t.dtype, types.Record):
                if t.layout != "C":
                    return False
    return True


@pytest.mark.parametrize("law", ["path", "surface"])
def test_controller_workspace_holds_the_coordinates_record_the_fused_kernel_writes(law) -> None:
    robot = Robot.builtin()
    if law == "path":
        manifold = Circle([0.83, 0.0, 0.9], 0.15, orientation=[0.0, math.pi / 4, math.pi - 0.1])
        ctl = KinematicPFC(robot, manifold, dt=DT)
        p = manifold.point_at(1.0) + np.array([0.0, 0.001, -0.002])
        dtype = ck.path_sample_dtype(robot.nq)
    else:
        manifold = Paraboloid.paper()
        ctl = KinematicSFC(robot, manifold, dt=DT)
        p = manifold.point_at(np.array([0.02, -0.01])) + np.array([0.0, 0.0, 0.002])
        dtype = skern.surface_sample_dtype(robot.nq)
    assert ctl._wsr.dtype.fields["coords"][0] == dtype
    q = robot.inverse_kinematics(p, [0.0, math.pi / 4, math.pi - 0.1], min_limit_margin=0.1)
    dq = np.zeros(robot.nq)
    ctl.reset(q, dq, 0.0)
    for k in range(3):
        ctl.step(q, dq, np.array([1.0, -2.0, 0.5, 0.0, 0.0, 0.0]), k * DT)
    assert ctl._hot_fused is not None  # the fused kernel ran
    coords = ctl._wsr["coords"]
    ms = ctl._ms
    for name in ARRAY_FIELDS:
        assert np.shares_memory(getattr(ms, name), coords)
        np.testing.assert_array_equal(getattr(ms, name), coords[name][0])
    # the position and Jacobian the coordinates saw are the robot's: Ĵ's rotational rows are J's
    rs = robot.compute(q, dq)
    np.testing.assert_allclose(coords["J_hat"][0][3:], rs.J[3:], rtol=0, atol=1e-12)
    kernel = ck.path_step if law == "path" else skern.surface_step
    assert _c_arrays_only(kernel), kernel.signatures

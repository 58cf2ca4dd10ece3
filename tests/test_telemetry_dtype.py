"""The telemetry row's layout comes from a dtype: its names are the keys users see."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from vfix.control import AdmittanceController, DynamicPFC, DynamicSFC, KinematicPFC, KinematicSFC
from vfix.control.controller import law_telemetry_keys
from vfix.control.telemetry import telemetry_spec_of, telemetry_spec_of_dtype
from vfix.control.workspace import law_telemetry_dtype
from vfix.geometry import Circle, Line, Paraboloid
from vfix.robot import Robot

SIG = np.array([0.0, math.pi / 4, math.pi - 0.1])


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


def _line() -> Line:
    return Line([0.8, -0.1, 0.9], [0.8, 0.1, 0.9], orientation=SIG)


CASES: dict[str, Any] = {
    "kinematic PFC": lambda r: KinematicPFC(r, Circle([0.83, 0.0, 0.9], 0.15, orientation=SIG)),
    "dynamic PFC, release ends": lambda r: DynamicPFC(r, _line(), ends="release"),
    "kinematic PFC, stop ends, pull-in": lambda r: KinematicPFC(
        r, _line(), ends="stop", pull_in=True
    ),
    "kinematic SFC": lambda r: KinematicSFC(r, Paraboloid.paper()),
    "dynamic SFC": lambda r: DynamicSFC(r, Paraboloid.paper()),
    "admittance": lambda r: AdmittanceController(r),
}


@pytest.mark.parametrize("name", list(CASES))
def test_the_spec_is_the_dtypes_and_describes_the_telemetry_dict(robot, name) -> None:
    ctl = CASES[name](robot)
    manifold = getattr(ctl, "manifold", None)
    if manifold is None:
        p = np.array([0.83, 0.1, 0.9])
    elif manifold.k == 2:
        p = manifold.point_at(np.array([0.02, -0.01])) + np.array([0.0, 0.0, 0.002])
    else:
        lo, hi = manifold.domain[0]
        p = manifold.point_at(lo + 0.4 * (hi - lo)) + np.array([0.0, 0.0, 0.001])
    q = robot.inverse_kinematics(p, SIG, min_limit_margin=0.1)
    ctl.reset(q, np.zeros(6), 0.0)
    ctl.step(q, np.zeros(6), np.array([1.0, -2.0, 0.5, 0.0, 0.1, 0.0]), 0.001)
    dtype = ctl.telemetry_dtype()
    spec = ctl.telemetry_spec()
    assert spec == telemetry_spec_of_dtype(dtype)
    assert [key for key, _s, _k in spec] == list(dtype.names)
    tel = ctl.telemetry()
    assert spec == telemetry_spec_of(tel)  # names, shapes and kinds of what telemetry() returns
    assert dtype.fields["mode"][0].kind == "i"
    assert dtype.fields["feasible"][0].kind == "b"


@pytest.mark.parametrize("k", [1, 2])
def test_the_law_keys_are_views_of_the_telemetry_record(k: int) -> None:
    """Each key of law_telemetry_keys reads its rows of the record the law kernel writes."""
    n = 6
    rec = np.zeros(1, dtype=np.dtype([("tel", law_telemetry_dtype(n))]))
    flat = rec.view(np.float64)
    flat[:] = np.arange(flat.size, dtype=float)
    keys = rec["tel"].view(law_telemetry_keys(k, n))[0]
    tel = rec[0]["tel"]
    np.testing.assert_array_equal(keys["eta_ref"], tel["x_p"][:k])
    np.testing.assert_array_equal(keys["xi_ref"], tel["x_p"][k:3])
    np.testing.assert_array_equal(keys["phi_pd"], tel["x_p"][3:])
    np.testing.assert_array_equal(keys["command"], tel["cmd"])
    assert keys["xi_desired"].shape == (3 - k,)

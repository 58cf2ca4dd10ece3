"""Law results as enums, named workspace records, and no silent non-finite command."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix.control import KinematicPFC
from vfix.control.workspace import (
    F_INFEASIBLE,
    LAW_STATUS_MASK,
    LawStatus,
    SampleFlag,
    field_offset,
    law_status,
    manifold_workspace_dtype,
    new_workspace,
)
from vfix.errors import NumericalError
from vfix.geometry import Circle
from vfix.geometry._curve_kernels import path_sample_dtype
from vfix.robot import Robot

SIG = np.array([0.0, math.pi / 4, math.pi - 0.1])


def test_law_status_and_sample_flags_do_not_overlap() -> None:
    """Every LawStatus fits below the flag bits, so a whole-sample code decodes uniquely."""
    assert max(LawStatus) <= LAW_STATUS_MASK
    for flag in SampleFlag:
        assert int(flag) & LAW_STATUS_MASK == 0
    for status in LawStatus:
        assert law_status(int(status) | F_INFEASIBLE) is status


@pytest.mark.parametrize("n", [6, 7])
def test_workspace_records_are_sized_by_the_joint_count(n: int) -> None:
    """The command, J_a, the friction state and the coordinates follow n; the flat view
    aliases the record."""
    ws, flat = new_workspace(manifold_workspace_dtype(n, path_sample_dtype(n)))
    w = ws[0]
    assert w["robot"]["J"].shape == (6, n) and w["robot"]["D"].shape == (n, n)
    assert w["law"]["tel"]["cmd"].shape == (n,)
    assert w["coords"]["J_hat"].shape == (6, n)
    assert w["J_a"].shape == (6, n)
    assert w["fc"]["D_prev"].shape == (n, n)
    w["law"]["tel"]["cmd"][n - 1] = 7.0
    assert flat[field_offset(ws.dtype, "law", "tel", "cmd") + n - 1] == 7.0
    assert flat[field_offset(ws.dtype, "one")] == 1.0


def test_a_non_finite_command_raises_numerical_error_naming_it() -> None:
    """A numerical failure inside the law kernel (here an infinite gain planted in its record)
    is a NumericalError with the command in the message, never a returned inf/NaN."""
    robot = Robot.builtin()
    circle = Circle([0.83, 0.0, 0.9], 0.15, orientation=SIG)
    law = KinematicPFC(robot, circle)
    q = robot.inverse_kinematics(circle.point_at(0.4), SIG)
    law.reset(q, np.zeros(6), 0.0)
    law.step(q, np.zeros(6), np.zeros(6), 0.0)
    law._P["a1"][:] = math.inf  # a planted numerical failure
    q1 = q + 1e-4
    with pytest.raises(NumericalError, match="non-finite") as err:
        law.step(q1, np.zeros(6), np.zeros(6), 1e-3)
    assert not np.all(np.isfinite(err.value.value))

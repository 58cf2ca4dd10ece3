"""The robot-interface contract (vfix.drivers.contract) and the real-time runner.

There is no robot on this machine: the runner is tested with a fake RobotInterface that counts
calls and injects missed periods, and with the MuJoCo plant behind the contract. No timing
assertions: counts and logic only.
"""

from __future__ import annotations

import numpy as np
import pytest

from vfix.drivers.contract import CommandKind, JointLimits, RobotInterface, RobotReading
from vfix.errors import ConfigurationError, DriverError, VfixError


# ----------------------------------------------------------------------------- the contract
def test_command_kind_maps_the_controllers_command_mode():
    assert CommandKind.of("torque") is CommandKind.TORQUE
    assert CommandKind.of("velocity") is CommandKind.VELOCITY
    assert CommandKind.of(CommandKind.TORQUE) is CommandKind.TORQUE
    with pytest.raises(ConfigurationError, match="'position'"):
        CommandKind.of("position")


def test_reading_is_preallocated_with_the_documented_shapes():
    r = RobotReading.zeros(7)
    assert r.q.shape == r.dq.shape == r.tau.shape == (7,)
    assert r.wrench.shape == r.wrench_sensor.shape == (6,)
    assert np.isnan(r.wrench_sensor).all() and np.isnan(r.tau).all()
    assert r.q.flags.c_contiguous and r.q.dtype == np.float64
    with pytest.raises(ConfigurationError, match="wrench"):
        RobotReading(q=np.zeros(6), dq=np.zeros(6), wrench=np.zeros(3))


def test_joint_limits_fill_unknown_rates_with_inf_and_refuse_bad_ranges():
    lim = JointLimits(q_min=[-1.0] * 6, q_max=[1.0] * 6, dq_max=2.0)
    assert lim.n == 6 and np.all(lim.dq_max == 2.0) and np.all(np.isinf(lim.dtau_max))
    assert lim.to_dict()["tau_max"] == [None] * 6
    with pytest.raises(ConfigurationError, match="q_min < q_max"):
        JointLimits(q_min=[1.0] * 6, q_max=[-1.0] * 6, dq_max=2.0)
    with pytest.raises(ConfigurationError, match="dq_max"):
        JointLimits(q_min=[-1.0] * 6, q_max=[1.0] * 6, dq_max=0.0)


def test_the_contract_is_abstract_and_driver_errors_are_vfix_errors():
    with pytest.raises(TypeError):
        RobotInterface()  # type: ignore[abstract]
    assert issubclass(DriverError, VfixError)

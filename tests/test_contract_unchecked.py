"""ControllerBase.step_unchecked: the step without the contract's per-call input check, on a
law, through the forwarding wrapper base, and on a wrapper that overrides step."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from vfix.control.contract import ControllerBase, ForwardingController
from vfix.errors import ConfigurationError
from vfix.fixtures.fr_handover import unchecked_step


class _Law(ControllerBase):
    """τ = K q + D q̇ + Jᵀ-like sum of the wrench, plus t; counts its samples."""

    command_mode = "torque"

    def __init__(self) -> None:
        self.calls = 0

    def reset(self, q: np.ndarray, dq: np.ndarray, t: float = 0.0) -> None:
        self.calls = 0

    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        self.calls += 1
        return 2.0 * q - 0.5 * dq + wrench[:3].sum() + wrench[3:].sum() * 0.1 + t

    def telemetry(self) -> dict[str, Any]:
        return {"calls": self.calls}


class _Logging(ForwardingController):
    """A wrapper that changes nothing of the sample (forwards step)."""


class _Scaling(ForwardingController):
    """A wrapper that overrides step: twice the law's command."""

    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        return 2.0 * self._inner.step(q, dq, wrench, t)


Q = np.linspace(-1.0, 1.0, 6)
DQ = np.linspace(0.3, -0.2, 6)
W = np.array([1.0, -2.0, 0.5, 0.1, 0.2, -0.3])


def _expected(t: float) -> np.ndarray:
    return 2.0 * Q - 0.5 * DQ + W[:3].sum() + W[3:].sum() * 0.1 + t


@pytest.mark.parametrize("wrap", [None, _Logging, lambda law: _Logging(_Logging(law))])
def test_unchecked_equals_checked_on_valid_input(wrap: Any) -> None:
    law = _Law()
    ctl = law if wrap is None else wrap(law)
    ctl.reset(Q, DQ, 0.0)
    checked = ctl.step(Q, DQ, W, 0.001)
    np.testing.assert_array_equal(checked, _expected(0.001))
    np.testing.assert_array_equal(ctl.step_unchecked(Q, DQ, W, 0.001), checked)
    np.testing.assert_array_equal(ctl.step_unchecked(Q, DQ, W, 0.002), _expected(0.002))
    assert law.calls == 3  # forwarded to the law itself, once per call


@pytest.mark.parametrize("wrap", [None, _Logging])
def test_unchecked_skips_the_check_on_purpose(wrap: Any) -> None:
    law = _Law()
    ctl = law if wrap is None else wrap(law)
    ctl.reset(Q, DQ, 0.0)
    ctl.step(Q, DQ, W, 1.0)
    # time running backwards: the checked step refuses it, the unchecked one does not look
    with pytest.raises(ConfigurationError, match="runs backwards"):
        ctl.step(Q, DQ, W, 0.5)
    np.testing.assert_array_equal(ctl.step_unchecked(Q, DQ, W, 0.5), _expected(0.5))
    # a list wrench is not converted: only the law's own arithmetic sees it
    with pytest.raises(ConfigurationError, match="wrench"):
        ctl.step(Q, DQ, [1.0, 2.0], 1.0)
    with pytest.raises((TypeError, AttributeError)):
        ctl.step_unchecked(Q, DQ, [1.0, 2.0], 1.0)
    # nor is the time record of the check advanced: t = 1.0 is still the last checked time
    ctl.step_unchecked(Q, DQ, W, 5.0)
    ctl.step(Q, DQ, W, 1.0)


def test_a_wrapper_overriding_step_gets_its_own_step_unchecked() -> None:
    law = _Law()
    ctl = _Scaling(law)
    ctl.reset(Q, DQ, 0.0)
    np.testing.assert_array_equal(ctl.step_unchecked(Q, DQ, W, 0.25), 2.0 * _expected(0.25))
    assert type(ctl).step_unchecked is not ForwardingController.step_unchecked
    # the wrapper's own check is skipped; the law it calls still checks its inputs
    with pytest.raises(ConfigurationError, match="runs backwards"):
        ctl.step_unchecked(Q, DQ, W, 0.1)


def test_forbidden_region_hand_over_uses_the_public_method() -> None:
    law = _Law()
    law.reset(Q, DQ, 0.0)
    step = unchecked_step(law)
    assert step == law.step_unchecked
    np.testing.assert_array_equal(step(Q, DQ, W, 0.0), law.step(Q, DQ, W, 0.0))

"""Fault injection per law family under ``vfix run``'s default supervisor (issue 11).

Each case (tests/fault_cases.py) runs a built-in hard path scenario (dynamic PFC in torque
mode, kinematic PFC in velocity mode) with a fault injected at t = 0.3 s and measures from the
plant log: the fallback comes in the sample that sees the fault (stale: after
``stale_samples``), the command stays finite and inside the limits, the TCP speed stays
bounded, and the fault is in the log (telemetry ``supervisor``) and in the supervisor's events.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from fault_cases import FAULTS, LAWS, inject

EXPECTED = {
    "ft_nan": ("sensor_nonfinite", 0),
    "ft_stale": ("sensor_stale", 48),  # 50 unchanged readings, the first equals the last good
    "bias_jump_30N": ("sensor_jump", 0),
    "spike_500N": ("sensor_jump", 0),
    "encoder_nan": ("state_nonfinite", 0),
    "push_300N": ("sensor_nonfinite", 0),
}
# peak TCP speed after the fault [m/s]: braked (dynamic) / held (kinematic); with a 300 N push
# the braked arm yields at most ~0.4 m/s (issue 11 measured 6.6 m/s for the old fallback)
SPEED = {"push_300N": 0.45}


@pytest.mark.parametrize("law", sorted(LAWS))
@pytest.mark.parametrize("fault", FAULTS)
def test_fault_falls_back_at_once_with_a_bounded_command_and_speed(law, fault):
    r = inject(law, fault)
    name, delay = EXPECTED[fault]
    assert r.samples_to_fallback == delay, r
    assert name in r.faults
    assert r.command_ok
    assert r.peak_speed <= SPEED.get(fault, 0.05), r.peak_speed
    fallbacks = [e for e in r.events if e["event"] == "fallback"]
    assert fallbacks and name in fallbacks[0]["faults"]
    assert fallbacks[0]["time"] == pytest.approx(0.3 + 1e-3 * delay, abs=1.5e-3)

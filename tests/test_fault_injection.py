"""Fault injection per law family and fixture kind under ``vfix run``'s default supervisor
(issue 11).

Each case (tests/fault_cases.py) runs a built-in scenario (a hard path under the dynamic PFC in
torque mode and the kinematic PFC in velocity mode; for the model-residual faults also a hard
surface per law family and the forbidden region of paper-ex4) with a fault injected at
t = 0.3 s and measures from the plant log: the fault is detected (sensor faults in the sample
that sees them, stale after ``stale_samples``, payload errors and bias drifts by the model
residual within its filter time), the fallback comes in the sample of the detection, the
command stays finite and inside the limits, the TCP speed stays bounded, and the fault is in
the log (telemetry ``supervisor``) and in the supervisor's events. ``vfix run`` writes the
fault's name into ``metrics.json`` and ``log.npz``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from fault_cases import FAULTS, KINDS, LAWS, RESIDUAL_FAULTS, T_FAULT, inject

EXPECTED = {
    "ft_nan": ("sensor_nonfinite", 0),
    "ft_stale": ("sensor_stale", 48),  # 50 unchanged readings, the first equals the last good
    "bias_jump_30N": ("sensor_jump", 0),
    "spike_500N": ("sensor_jump", 0),
    "encoder_nan": ("state_nonfinite", 0),
    "push_300N": ("sensor_nonfinite", 0),
    # the residual's filter (K_O = 20/s), friction dead band and threshold (10 N, 2 N m): a
    # 3.5 kg payload error (34 N) within 0.25 s, a 50 N/s bias drift before it reaches 45 N
    "payload_2x": ("model_residual", 250),
    "bias_drift": ("model_residual", 900),
}
EXACT = {"ft_nan", "ft_stale", "bias_jump_30N", "spike_500N", "encoder_nan", "push_300N"}
# peak TCP speed after the fault [m/s]: braked (dynamic) / held (kinematic); with a 300 N push
# the braked arm yields at most ~0.4 m/s (issue 11 measured 6.6 m/s for the old fallback)
# before a drifting bias is detected, the law moves the tool as it would for a push of that size
# (0.08 m/s along a surface): the bound of slow hand guiding
SPEED = {"push_300N": 0.45, "bias_drift": 0.15}


def _check(r, fault):
    name, delay = EXPECTED[fault]
    assert r.k_detect is not None and r.k_fallback is not None, r
    # the fallback comes in the sample that detects the fault
    assert r.k_fallback - r.k_detect <= 1, r
    if fault in EXACT:
        assert r.samples_to_fallback == delay, r
    else:
        assert 0 < r.samples_to_fallback <= delay, r
    assert name in r.faults
    assert r.command_ok
    assert r.peak_speed <= SPEED.get(fault, 0.05), r.peak_speed
    fallbacks = [e for e in r.events if e["event"] == "fallback"]
    assert fallbacks and name in fallbacks[0]["faults"]
    assert fallbacks[0]["time"] == pytest.approx(1e-3 * r.k_fallback, abs=1.5e-3)
    # the event counts a stale sensor from its first frozen reading (= the last good one)
    assert fallbacks[0]["samples_to_fallback"] == (delay + 1 if fault == "ft_stale" else 0)


@pytest.mark.parametrize("law", sorted(LAWS))
@pytest.mark.parametrize("fault", FAULTS)
def test_fault_falls_back_at_once_with_a_bounded_command_and_speed(law, fault):
    r = inject(law, fault)
    _check(r, fault)
    if fault == "bias_jump_30N":
        # the bias stays in the reading: the latch must not release (dwell 0.5 s)
        assert not r.released, r.events


@pytest.mark.parametrize(("law", "kind"), sorted(KINDS))
@pytest.mark.parametrize("fault", RESIDUAL_FAULTS)
def test_model_residual_detects_payload_and_bias_drift_per_fixture_kind(law, kind, fault):
    _check(inject(law, fault, KINDS[(law, kind)]), fault)


def test_vfix_run_names_a_biased_sensor_in_metrics_and_log(tmp_path):
    from vfix.cli.main import main
    from vfix.scenarios.scenario import _builtin_dir
    from vfix.sim.log import SimLog

    src = (_builtin_dir() / f"{LAWS['kinematic']}.toml").read_text()
    # a 30 N bias from the first sample (no jump): only the model residual sees it
    text = src.replace(
        "[plant.sensor]\n", "[plant.sensor]\nbias = [30.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n"
    )
    f = tmp_path / "biased.toml"
    f.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out), "--duration", "0.4", "--no-figures",
                 "--quiet"]) == 3  # fmt: skip
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "failed"
    events = m["supervisor"]["events"]
    assert events and "model_residual" in events[0]["faults"]
    log = SimLog.load(out)
    meta_events = log.meta["supervisor_events"]
    assert meta_events[0]["faults"] == events[0]["faults"]
    code = np.asarray(log.telemetry["supervisor"]).astype(int)
    k = int(np.flatnonzero(code)[0])
    assert 0 < k * log.dt < T_FAULT  # within the observer's filter time of the start

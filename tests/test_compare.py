"""``vfix compare``: the side-by-side run of the PFC/SFC fixture and the baselines."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from vfix.errors import ConfigurationError
from vfix.scenarios.compare import (
    GUIDANCE_METHODS,
    _completion_time,
    _TimedController,
    compare,
    run_comparison,
)


class _Ramp:
    """A hand target moving from 0 to 1 m along x over [1, 3] s, then resting."""

    duration = 3.0

    def position(self, t: float) -> np.ndarray:
        return np.array([min(max(t - 1.0, 0.0) / 2.0, 1.0), 0.0, 0.0])


def test_completion_time_is_first_arrival_within_5mm_after_the_target_settles() -> None:
    t = np.arange(0.0, 6.0, 1e-3)
    x = np.clip((t - 1.5) / 2.0, 0.0, 1.0)  # the tool lags the target by 0.5 s
    log = SimpleNamespace(t=t, p_tcp=np.column_stack((x, 0 * t, 0 * t)))
    tc, done = _completion_time(log, _Ramp(), 6.0)
    assert done
    assert abs(tc - (1.5 + 2.0 * (1.0 - 5e-3))) < 2e-3  # x reaches 0.995 m


def test_completion_time_is_the_duration_when_never_reached() -> None:
    t = np.arange(0.0, 4.0, 1e-3)
    log = SimpleNamespace(t=t, p_tcp=np.zeros((t.size, 3)))
    tc, done = _completion_time(log, _Ramp(), 4.0)
    assert not done and tc == 4.0


def test_completion_time_ignores_passing_the_final_point_before_the_target_settles() -> None:
    """A round trip ends where it started: being there at t = 0 does not count."""

    class RoundTrip:
        duration = 4.0

        def position(self, t: float) -> np.ndarray:
            return np.array([math.sin(math.pi * min(t, 4.0) / 4.0), 0.0, 0.0])

    t = np.arange(0.0, 6.0, 1e-3)
    x = np.sin(math.pi * np.clip(t - 0.5, 0.0, 4.0) / 4.0)
    log = SimpleNamespace(t=t, p_tcp=np.column_stack((x, 0 * t, 0 * t)))
    tc, done = _completion_time(log, RoundTrip(), 6.0)
    assert done and tc > 3.5


def test_timing_proxy_records_one_time_per_step_and_forwards_everything() -> None:
    class Inner:
        command_mode = "velocity"
        mode_names = ("a",)

        def __init__(self) -> None:
            self.calls = 0

        def reset(self, q, dq, t=0.0):
            self.calls = 0

        def step(self, q, dq, w, t):
            self.calls += 1
            return np.full(6, t)

        def telemetry(self):
            return {"calls": self.calls}

    proxy = _TimedController(Inner(), 10)
    proxy.reset(np.zeros(6), np.zeros(6), 0.0)
    z = np.zeros(6)  # (the controller contract refuses q = None)
    for k in range(7):
        np.testing.assert_array_equal(proxy.step(z, z, z, 0.1 * k), np.full(6, 0.1 * k))
    assert proxy.count == 7
    assert np.all(proxy.times[:7] > 0) and np.all(proxy.times[7:] == 0)
    assert proxy.telemetry() == {"calls": 7}
    assert proxy.command_mode == "velocity" and proxy.mode_names == ("a",)


def test_compare_rejects_a_method_that_does_not_apply() -> None:
    with pytest.raises(ConfigurationError, match="does not apply"):
        run_comparison("paper-ex2", methods=["fixture", "wormhole"], duration=0.01)


def test_short_compare_of_paper_ex2_has_a_row_per_method_with_finite_numbers(tmp_path) -> None:
    pytest.importorskip(
        "qpsolvers", reason="the QP baseline needs the 'qp' extra: pip install 'vfix[qp]'"
    )
    table = compare("paper-ex2", out=tmp_path, duration=2.0)
    doc = json.loads((tmp_path / "compare.json").read_text())
    assert (tmp_path / "compare.md").read_text() == table
    assert (tmp_path / "compare.png").stat().st_size > 1000
    assert [m["key"] for m in doc["methods"]] == list(GUIDANCE_METHODS)
    body = [line for line in table.splitlines() if line.startswith("| ")][1:]
    assert len(body) == len(GUIDANCE_METHODS)
    for m, line in zip(doc["methods"], body, strict=True):
        assert line.startswith(f"| {m['label']} |")
        assert m["status"] == "ok", m["status"]
        assert m["plant"] == "velocity"
        for key in (
            "deviation_max_mm",
            "deviation_rms_mm",
            "effort_Ns",
            "peak_normal_force_N",
            "time_to_complete_s",
            "step_us_median",
            "step_us_p99",
        ):
            assert isinstance(m[key], float) and math.isfinite(m[key]), (m["key"], key, m[key])
        assert 0.0 <= m["deviation_rms_mm"] <= m["deviation_max_mm"]
        assert m["step_us_median"] <= m["step_us_p99"]
        assert m["samples"] == 2000
    # same seeded trial for everyone: the operator's effort differs only through the response
    efforts = [m["effort_Ns"] for m in doc["methods"]]
    assert max(efforts) < 1.5 * min(efforts)
    assert any(line.startswith("- step cost:") for line in doc["targets"])


def test_the_old_baselines_compare_location_names_the_new_one():
    """What shipped keeps working or says where it went (vfix.baselines.compare moved)."""
    import importlib

    import vfix.baselines as b

    with pytest.raises(ImportError, match=r"vfix\.scenarios\.compare"):
        importlib.import_module("vfix.baselines.compare")
    for name in ("compare", "run_comparison"):
        with pytest.raises(AttributeError, match=rf"from vfix\.scenarios\.compare import {name}"):
            getattr(b, name)

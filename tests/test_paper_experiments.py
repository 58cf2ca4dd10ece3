"""The paper's five experiments (SPEC §7, issue targets), each run in full against the MuJoCo
plant with its plant effects on; the headline metric is computed from the PLANT log (TCP pose
and applied operator wrench) by vfix.report.summary, not from controller state."""

from __future__ import annotations

import numpy as np
import pytest

from vfix.report.summary import summarize
from vfix.scenarios import load_scenario
from vfix.sim import run


def _run(name: str) -> dict:
    return _run_with_log(name)[2]


def _run_with_log(name: str) -> tuple:
    built = load_scenario(name).build()
    log = run(built.plant, built.controller, built.operator, built.duration, robot=built.robot)
    assert np.all(np.isfinite(log.p_tcp))
    return built, log, summarize(built, log)


def _target(metrics: dict, key: str) -> float:
    entry = metrics["targets"][key]
    assert entry["met"], f"{key}: ours {entry['ours']} vs target {entry['target']}"
    return float(entry["ours"])


def test_sec4_moving_along_the_paraboloid_needs_less_than_20_N():
    m = _run("paper-sec4")
    assert _target(m, "sec4_tangential_force_peak") <= 20.0


def test_ex1_soft_path_deviation_follows_the_normal_force_over_k():
    m = _run("paper-ex1")
    slope = m["headline"]["xi3_vs_tau_pitchfork_over_k"]["slope"]
    r = m["headline"]["xi3_vs_tau_pitchfork_over_k"]["r"]
    assert 0.9 <= slope <= 1.1 and r >= 0.95
    # both directions are reported, failures included (issue 10)
    assert {"ex1_xi1_slope", "ex1_xi1_correlation"} <= set(m["targets"])


def test_ex2_hard_path_keeps_plant_deviation_below_0p1mm_under_a_60N_push():
    m = _run("paper-ex2")
    assert m["headline"]["normal_force_peak_push"] >= 50.0
    assert m["headline"]["xi_max"] <= 0.1e-3
    # the honest figure (issue 10): distance from the spline itself, its open ends included
    assert m["headline"]["distance_max"] <= 0.05e-3
    assert _target(m, "ex2_distance_max") <= 0.05e-3


def test_ex3_dynamic_path_tracks_the_20mm_0p5Hz_reference_within_0p1mm_rms():
    m = _run("paper-ex3")
    assert _target(m, "ex3_xi1_error_rms") <= 0.1e-3


def test_ex4_forbidden_region_penetration_below_0p05mm_through_every_state():
    built, log, m = _run_with_log("paper-ex4")
    # the depth into the region as a set (plant truth), at least the deepest single face
    assert m["headline"]["penetration_max"] <= 0.05e-3
    assert m["headline"]["penetration_max"] >= m["headline"]["penetration_face_max"]
    assert m["headline"]["unbounded_time"] == 0.0
    # bumpless switching: no joint torque at its limit (plant τ), TCP acceleration from the
    # plant's v_tcp by a plain finite difference over the sample period (no filter) <= 10 m/s²
    tau_max = np.asarray(built.robot.tau_max)
    assert np.count_nonzero(np.any(np.abs(log.tau) >= tau_max - 1e-9, axis=1)) == 0
    acc = np.linalg.norm(np.diff(log.v_tcp, axis=0), axis=1) / log.dt
    assert acc.max() <= 10.0
    assert m["torque_limit_samples"] == 0
    assert m["peak_tcp_acceleration"] == pytest.approx(acc.max(), rel=1e-12)
    assert m["headline"]["state_sequence"] == [
        "FREE",
        "SURFACE:dome",
        "FREE",
        "SURFACE:cylinder",
        "EDGE:cylinder|floor",
        "SURFACE:floor",
        "FREE",
    ]


@pytest.mark.parametrize("name", ["paper-sec4", "paper-ex1", "paper-ex2", "paper-ex3", "paper-ex4"])
def test_paper_scenarios_declare_their_experiment(name):
    assert load_scenario(name).data["experiment"] == name.split("-")[1]

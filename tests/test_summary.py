"""Run summaries on synthetic logs with known geometry: metrics equal hand-computed values."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from vfix.control.gains import Impedance
from vfix.control.references import SinusoidalDeviation
from vfix.errors import ConfigurationError
from vfix.geometry import Circle, Plane
from vfix.report.summary import (
    linear_fit,
    manifold_series,
    mode_statistics,
    parse_segments,
    relative_euler_series,
    sinusoid_tracking_error,
    summarize,
    target_entry,
    write_outputs,
)
from vfix.sim.log import SimLog

DT = 1e-3
CENTER = np.array([0.83, 0.0, 0.9])
RADIUS = 0.15


def make_log(p, *, wrench=None, v=None, mode=None, mode_names=(), telemetry=None, R=None):
    """A SimLog with the given TCP positions (N, 3) and zeros elsewhere."""
    p = np.asarray(p, dtype=float)
    n = p.shape[0]
    z6 = np.zeros((n, 6))
    return SimLog(
        t=np.arange(n) * DT,
        q=z6.copy(),
        dq=z6.copy(),
        p_tcp=p,
        R_tcp=np.repeat(np.eye(3)[None], n, axis=0) if R is None else R,
        v_tcp=np.zeros((n, 3)) if v is None else np.asarray(v, float),
        omega_tcp=np.zeros((n, 3)),
        wrench_true=z6.copy() if wrench is None else np.asarray(wrench, float),
        wrench_meas=z6.copy(),
        wrench_sensor=z6.copy(),
        command=z6.copy(),
        tau=z6.copy(),
        mode=np.zeros(n, dtype=np.int64) if mode is None else np.asarray(mode),
        mode_names=list(mode_names),
        telemetry=dict(telemetry or {}),
        meta={"dt": DT},
    )


def make_built(manifold=None, *, experiment=None, region=None, controller=None, analysis=None):
    kind = "forbidden_region" if region is not None else "guidance"
    data = {"kind": kind} | ({"experiment": experiment} if experiment else {})
    return SimpleNamespace(
        scenario=SimpleNamespace(name="synthetic", title="synthetic run", kind=kind, data=data),
        manifolds=[] if manifold is None else [manifold],
        region=region,
        fixture=None,
        controller=controller
        or SimpleNamespace(impedance=Impedance.paper(), transversal="soft", orientation="hard"),
        analysis=dict(analysis or {}),
        seed=7,
        plant=None,
    )


def circle_trajectory(n, radial, vertical):
    """Points at angle θ_i = 2π i/n with radial offset radial(t) and height offset vertical(t)."""
    t = np.arange(n) * DT
    th = 2.0 * math.pi * np.arange(n) / n
    rho = RADIUS + radial(t)
    p = np.column_stack(
        [CENTER[0] + rho * np.cos(th), CENTER[1] + rho * np.sin(th), CENTER[2] + vertical(t)]
    )
    return t, th, p


def test_summarize_circle_deviation_max_and_rms_equal_hand_computed_values():
    n = 1200
    A, B = 1.5e-3, 0.8e-3
    t, _, p = circle_trajectory(
        n, lambda t: A * np.sin(2 * math.pi * 2 * t), lambda t: B * np.cos(2 * math.pi * 3 * t)
    )
    dist = np.hypot(A * np.sin(2 * math.pi * 2 * t), B * np.cos(2 * math.pi * 3 * t))
    wrench = np.zeros((n, 6))
    wrench[:, :3] = (3.0, 4.0, 0.0)
    out = summarize(make_built(Circle(CENTER, RADIUS)), make_log(p, wrench=wrench))
    assert out["deviation_max"] == pytest.approx(dist.max(), abs=1e-12)
    assert out["deviation_rms"] == pytest.approx(math.sqrt(np.mean(dist**2)), abs=1e-12)
    assert out["peak_operator_force"] == pytest.approx(5.0, abs=1e-12)
    assert out["rms_operator_force"] == pytest.approx(5.0, abs=1e-12)
    assert out["samples"] == n


def test_circle_series_xi_is_outward_radial_and_minus_height():
    n = 400
    t, _, p = circle_trajectory(n, lambda t: 2e-3 + 0 * t, lambda t: 1e-3 * np.sin(t * 10))
    s = manifold_series(make_log(p), Circle(CENTER, RADIUS))
    np.testing.assert_allclose(s.xi[:, 0], 2e-3, atol=1e-12)
    np.testing.assert_allclose(s.xi[:, 1], -1e-3 * np.sin(t * 10), atol=1e-12)


def test_summarize_plane_signed_deviation_matches_height_above_plane():
    rng = np.random.default_rng(3)
    n = 500
    p = np.column_stack(
        [0.9 + 0.05 * rng.standard_normal(n), 0.05 * rng.standard_normal(n), np.zeros(n)]
    )
    h = 1e-3 * rng.standard_normal(n)
    p[:, 2] = 0.7 + h
    out = summarize(make_built(Plane([0.0, 0.0, 0.7], [0.0, 0.0, 1.0])), make_log(p))
    assert out["deviation_max"] == pytest.approx(np.abs(h).max(), abs=1e-12)
    assert out["deviation_rms"] == pytest.approx(math.sqrt(np.mean(h**2)), abs=1e-12)
    assert out["xi_min"] == pytest.approx(h.min(), abs=1e-12)
    assert out["xi_max"] == pytest.approx(h.max(), abs=1e-12)


def test_ex3_tracking_error_equals_a_constant_radial_offset_of_half_a_millimetre():
    n = 3000
    a, f, offset = 0.02, 0.5, 0.5e-3
    _, _, p = circle_trajectory(
        n, lambda t: a * np.sin(2 * math.pi * f * t) + offset, lambda t: 0 * t
    )
    ctrl = SimpleNamespace(
        impedance=Impedance.paper(), transversal="hard", orientation="hard",
        deviation=SinusoidalDeviation([a, 0.0], f),
    )  # fmt: skip
    out = summarize(
        make_built(Circle(CENTER, RADIUS), experiment="ex3", controller=ctrl), make_log(p)
    )
    assert out["headline"]["xi1_error_rms"] == pytest.approx(offset, abs=1e-12)
    assert out["headline"]["xi1_error_max"] == pytest.approx(offset, abs=1e-12)
    entry = out["targets"]["ex3_xi1_error_rms"]
    assert entry["ours"] == pytest.approx(offset, abs=1e-12)
    assert entry["target"] == pytest.approx(1e-4)
    assert entry["met"] is False


def test_ex3_reference_from_analysis_gives_zero_error_on_an_exact_trajectory():
    n = 2000
    a, f = 0.02, 0.5
    _, _, p = circle_trajectory(n, lambda t: a * np.sin(2 * math.pi * f * t), lambda t: 0 * t)
    built = make_built(
        Circle(CENTER, RADIUS), experiment="ex3",
        analysis={"xi_ref_amplitude": a, "xi_ref_frequency": f},
    )  # fmt: skip
    out = summarize(built, make_log(p))
    assert out["headline"]["xi1_error_rms"] < 1e-12
    assert out["targets"]["ex3_xi1_error_rms"]["met"] is True


def test_sinusoid_tracking_error_of_a_known_sine_is_amplitude_over_sqrt2():
    t = np.arange(0, 4.0, DT)
    b = 3e-4
    xi = 0.02 * np.sin(2 * math.pi * 0.5 * t) + b * np.sin(2 * math.pi * 3.0 * t)
    err = sinusoid_tracking_error(t, xi, 0.02, 0.5)
    assert err["rms"] == pytest.approx(b / math.sqrt(2.0), rel=1e-9)
    assert err["max"] == pytest.approx(b, rel=1e-6)


def test_ex1_xi3_regresses_on_tau_over_k_with_slope_one_for_a_static_spring():
    n = 2000
    k = 5000.0
    t = np.arange(n) * DT
    F = 40.0 * np.clip(np.sin(math.pi * t / t[-1]), 0, None)  # push down, 0 -> 40 N -> 0
    _, _, p = circle_trajectory(
        n, lambda t: 0 * t, lambda t: -np.interp(t, np.arange(n) * DT, F) / k
    )
    wrench = np.zeros((n, 6))
    wrench[:, 2] = -F
    out = summarize(
        make_built(Circle(CENTER, RADIUS), experiment="ex1"), make_log(p, wrench=wrench)
    )
    fit = out["headline"]["xi3_vs_tau_pitchfork_over_k"]
    assert fit["slope"] == pytest.approx(1.0, abs=1e-9)
    assert fit["r"] == pytest.approx(1.0, abs=1e-9)
    assert out["targets"]["ex1_xi3_slope"]["met"] is True
    # both directions are reported (issue 10): no radial force -> the ξ1 fit fails and says why
    assert out["targets"]["ex1_xi1_slope"]["met"] is False
    assert "spans only 0.0 N" in out["targets"]["ex1_xi1_slope"]["note"]
    assert out["headline"]["xi_max_push"] == pytest.approx(40.0 / k, rel=1e-6)


def test_ex2_max_deviation_during_the_push_window_and_over_the_run():
    n = 2000
    t = np.arange(n) * DT
    radial = np.where((t >= 1.0) & (t <= 1.5), 3e-5, 1e-5)
    _, _, p = circle_trajectory(n, lambda tt: np.interp(tt, t, radial), lambda tt: 0 * tt)
    p[100, 2] += 5e-5  # the run's maximum, outside the push window: |ξ| = hypot(1e-5, 5e-5)
    built = make_built(
        Circle(CENTER, RADIUS), experiment="ex2", analysis={"push_window": [1.0, 1.5]}
    )
    out = summarize(built, make_log(p))
    assert out["headline"]["xi_max_push"] == pytest.approx(3e-5, abs=1e-12)
    assert out["headline"]["xi_max"] == pytest.approx(math.hypot(1e-5, 5e-5), abs=1e-12)
    assert out["targets"]["ex2_xi_max"]["met"] is True
    assert out["targets"]["ex2_xi_max"]["paper"] == pytest.approx(4e-4)


def test_sec4_force_to_move_ignores_samples_at_rest():
    n = 1000
    p = np.column_stack([np.linspace(0.8, 0.9, n), np.zeros(n), np.full(n, 0.7)])
    v = np.zeros((n, 3))
    v[:600, 0] = 0.1
    wrench = np.zeros((n, 6))
    wrench[:600, :3] = (12.0, 5.0, 30.0)  # tangential 13 N while moving
    wrench[600:, :3] = (80.0, 0.0, 0.0)  # at rest: not counted
    plane = Plane([0.0, 0.0, 0.7], [0.0, 0.0, 1.0])
    out = summarize(make_built(plane, experiment="sec4"), make_log(p, wrench=wrench, v=v))
    assert out["headline"]["tangential_force_peak"] == pytest.approx(13.0, abs=1e-9)
    assert out["headline"]["tangential_force_p95"] == pytest.approx(13.0, abs=1e-9)
    assert out["targets"]["sec4_tangential_force_peak"]["met"] is True
    assert out["headline"]["moving_time"] == pytest.approx(0.6, abs=1e-12)


class _Floor:
    """Stand-in region: feasible above z = 0.7 (signed distance z − 0.7), unbounded (+inf)
    beyond x = 1.5."""

    patches = ()

    def signed_distance(self, p):
        return math.inf if p[0] > 1.5 else float(p[2]) - 0.7


def test_ex4_penetration_time_in_state_and_switches_from_a_synthetic_region_log():
    n = 1000
    z = np.full(n, 0.8)
    z[300:500] = 0.7 - 3e-5  # penetration 0.03 mm in state SURFACE
    z[700] = 0.7 - 1e-4
    p = np.column_stack([np.full(n, 0.9), np.zeros(n), z])
    p[900:910] = (2.0, 0.0, 0.0)  # escaped beyond every patch: not a measurable penetration
    mode = np.zeros(n, dtype=np.int64)
    mode[300:500] = 1
    mode[650:800] = 1
    names = ["FREE", "SURFACE:floor"]
    built = make_built(
        experiment="ex4", region=_Floor(),
        analysis={"segments": [["A", 0.0, 0.299], ["B", 0.3, 0.5], ["C", 0.65, 0.799]]},
    )  # fmt: skip
    out = summarize(built, make_log(p, mode=mode, mode_names=names))
    h = out["headline"]
    assert h["penetration_max"] == pytest.approx(1e-4, abs=1e-12)
    assert out["penetration_max"] == pytest.approx(1e-4, abs=1e-12)
    assert h["time_in_state"]["FREE"] == pytest.approx(0.65, abs=1e-12)
    assert h["time_in_state"]["SURFACE:floor"] == pytest.approx(0.35, abs=1e-12)
    assert h["switches"] == 4
    assert [s["dominant_state"] for s in h["segments"]] == [
        "FREE",
        "SURFACE:floor",
        "SURFACE:floor",
    ]
    assert h["segments"][1]["penetration_max"] == pytest.approx(3e-5, abs=1e-12)
    assert out["targets"]["ex4_penetration_max"]["met"] is False
    assert h["unbounded_time"] == pytest.approx(10 * DT, abs=1e-12)
    assert out["region_unbounded_samples"] == 10
    assert out["targets"]["ex4_unbounded_time"]["met"] is False


def test_peak_tcp_acceleration_and_torque_limit_samples_from_the_plant_log():
    n = 200
    v = np.zeros((n, 3))
    v[100:, 0] = 0.004  # a 4 mm/s step in one 1 ms sample: 4 m/s²
    log = make_log(np.zeros((n, 3)), v=v)
    log.meta["plant"] = {"tau_max": [10.0, 20.0, 30.0, 1.0, 1.0, 1.0]}
    log.tau[50, 1] = -20.0  # at the limit
    log.tau[60:63, 5] = 1.5  # beyond (a clipped plant never gets here; counted anyway)
    log.tau[70, 0] = 9.99  # below
    out = summarize(make_built(Plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])), log)
    assert out["peak_tcp_acceleration"] == pytest.approx(4.0, rel=1e-9)
    assert out["torque_limit_samples"] == 4


def test_summary_is_strict_json_serializable():
    _, _, p = circle_trajectory(300, lambda t: 1e-3 + 0 * t, lambda t: 0 * t)
    out = summarize(make_built(Circle(CENTER, RADIUS), experiment="ex2"), make_log(p))
    json.dumps(out, allow_nan=False)


def test_mode_statistics_counts_runs_and_names_the_sequence():
    log = make_log(np.zeros((6, 3)), mode=[0, 0, 1, 1, 2, 0], mode_names=["FREE", "S", "E"])
    st = mode_statistics(log)
    assert st["switches"] == 3
    assert st["sequence"] == ["FREE", "S", "E", "FREE"]
    assert st["time_in_mode"]["FREE"] == pytest.approx(3 * DT)


def test_linear_fit_recovers_slope_intercept_and_unit_correlation():
    x = np.linspace(-1, 1, 50)
    fit = linear_fit(x, 2.5 * x - 0.3)
    assert fit["slope"] == pytest.approx(2.5)
    assert fit["intercept"] == pytest.approx(-0.3)
    assert fit["r"] == pytest.approx(1.0)
    assert math.isnan(linear_fit(np.ones(5), x[:5])["slope"])


def test_relative_euler_of_identical_rotations_is_zero_and_angle_matches_rot_z():
    e = np.array([[0.0, math.pi / 4, math.pi - 0.1]] * 2)
    from vfix.geometry.rotations import matrix_from_euler_zyx, rot_z

    R0 = matrix_from_euler_zyx(e[0])
    R = np.stack([R0, R0 @ rot_z(0.2)])
    phi, ang = relative_euler_series(e, R)
    np.testing.assert_allclose(phi[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(phi[1], [0.2, 0.0, 0.0], atol=1e-12)
    assert ang[1] == pytest.approx(0.2)


def test_target_entry_relations_and_missing_values():
    assert target_entry("x", 0.5, 1.0)["met"] is True
    assert target_entry("x", 1.5, 1.0)["met"] is False
    assert target_entry("x", 0.97, 0.95, relation=">=")["met"] is True
    assert target_entry("x", 1.05, (0.9, 1.1), relation="in")["met"] is True
    assert target_entry("x", float("nan"), 1.0)["met"] is False
    with pytest.raises(ConfigurationError, match="relation"):
        target_entry("x", 1.0, 1.0, relation="<")


def test_parse_segments_rejects_reversed_windows():
    assert parse_segments({"segments": [["A", 0.0, 1.0]]}) == [("A", 0.0, 1.0)]
    with pytest.raises(ConfigurationError, match="t0 < t1"):
        parse_segments({"segments": [["A", 2.0, 1.0]]})
    with pytest.raises(ConfigurationError, match=r"\[label, t0, t1\]"):
        parse_segments({"segments": [["A", 2.0]]})


def test_write_outputs_writes_log_metrics_and_lists_figures(tmp_path):
    _, _, p = circle_trajectory(300, lambda t: 1e-3 + 0 * t, lambda t: 0 * t)
    log = make_log(p)
    built = make_built(Circle(CENTER, RADIUS))
    metrics = summarize(built, log)
    files = write_outputs(built, log, metrics, tmp_path, figures=True)
    assert (tmp_path / "log.npz").is_file()
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["deviation_max"] == pytest.approx(1e-3, abs=1e-12)
    assert sorted(saved["figures"]) == sorted(
        ["manifold.png", "manifold.pdf", "states.png", "states.pdf"]
    )
    assert all(f.is_file() and f.stat().st_size > 0 for f in files)
    assert SimLog.load(tmp_path).p_tcp.shape == (300, 3)


def test_the_distance_headline_sees_a_tool_beyond_the_end_of_a_path_and_the_edge_of_a_patch():
    # issue 10: ξ of a point beyond an open end / a patch edge is ~0 (it measures the distance
    # from the continued manifold); the headline distance is to the manifold itself
    from vfix.geometry import Line

    line = Line([0.8, 0.0, 0.9], [0.9, 0.0, 0.9])
    p = np.array([[0.85, 0.0, 0.9], [0.93, 0.0, 0.9], [0.95, 0.0, 0.9]])  # 50 mm beyond the end
    out = summarize(make_built(line, experiment="ex2"), make_log(p))
    assert out["headline"]["distance_max"] == pytest.approx(0.05, abs=1e-12)
    assert out["headline"]["xi_max"] == pytest.approx(0.0, abs=1e-12)
    assert out["deviation_max"] == pytest.approx(0.05, abs=1e-12)
    assert out["targets"]["ex2_distance_max"]["met"] is False
    assert "open end" in out["targets"]["ex2_distance_max"]["note"]
    patch = Plane([0.8, 0.0, 0.9], [0.0, 0.0, 1.0], bounds=[[-0.1, 0.1], [-0.1, 0.1]])
    q = np.array([[0.8, 0.0, 0.9], [0.93, 0.0, 0.903]])  # 30 mm beyond the θ1 edge, 3 mm up
    out = summarize(make_built(patch), make_log(q))
    assert out["deviation_max"] == pytest.approx(math.hypot(0.03, 0.003), abs=1e-12)

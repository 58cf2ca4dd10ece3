"""The reproduction report from prepared run directories (reuse=True: nothing is simulated)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from matplotlib.figure import Figure

from vfix.report.reproduction import (
    PAPER_SCENARIOS,
    format_target,
    format_value,
    table_row,
    write_report,
)
from vfix.report.summary import target_entry

TARGETS = {
    "paper-sec4": {
        "sec4_tangential_force_peak": target_entry(
            "peak tangential operator force while moving", 14.237, 20.0,
            paper=20.0, paper_text="< 20 N", unit="N",
        ),
    },
    "paper-ex1": {
        "ex1_xi3_slope": target_entry(
            "slope of xi3", 0.98765, (0.9, 1.1), relation="in", paper_text="ξ follows τ"
        ),
    },
    "paper-ex2": {
        "ex2_xi_max": target_entry(
            "max |ξ| over the whole run (plant truth)", 3.21e-5, 1e-4,
            paper=4e-4, paper_text="< 0.4 mm", unit="mm", scale=1e3,
        ),
    },
    "paper-ex3": {
        "ex3_xi1_error_rms": target_entry(
            "RMS of ξ1 − ξ1^p (plant truth)", 2.5e-4, 1e-4,
            paper_text="follows without noticeable error", unit="mm", scale=1e3,
        ),
    },
    "paper-ex4": {
        "ex4_penetration_max": target_entry(
            "max penetration of the forbidden region (plant truth)", 1.234e-5, 5e-5,
            paper=2e-4, paper_text="< 0.2 mm", unit="mm", scale=1e3,
        ),
    },
}  # fmt: skip


def _prepare(runs):
    for name, targets in TARGETS.items():
        d = runs / name
        d.mkdir(parents=True)
        fig = Figure(figsize=(2, 1.5))
        ax = fig.add_subplot()
        ax.plot(np.arange(3), np.arange(3))
        fig.savefig(d / "fig_states.png", dpi=40)
        metrics = {
            "scenario": name,
            "title": f"title of {name}",
            "seed": 11,
            "duration": 2.5,
            "peak_operator_force": 42.125,
            "plant": {
                "dt": 0.001, "substeps": 2, "integrator": "implicitfast", "friction": True,
                "command_mode": "velocity", "servo_bandwidth_hz": 30.0,
                "viscous": [1.0, 2.0], "coulomb": [3.0, 4.0],
                "sensor": {"noise_std_force": 0.5, "noise_std_torque": 0.02,
                           "bias": [0.3, 0, 0, 0, 0, 0], "cutoff_hz": 100.0},
            },
            "headline": {"segments": [{"label": "D", "t0": 1.0, "t1": 2.0,
                                       "dominant_state": "SURFACE:cyl",
                                       "penetration_max": 2e-6}]}
            if name == "paper-ex4" else {"xi_max": 1.5e-5},
            "targets": targets,
            "figures": ["fig_states.png"],
        }  # fmt: skip
        (d / "metrics.json").write_text(json.dumps(metrics))


def test_report_rows_carry_the_numbers_of_each_metrics_json(tmp_path):
    runs = tmp_path / "runs"
    _prepare(runs)
    out = write_report(runs, tmp_path / "docs" / "reproduction.md", reuse=True)
    text = out.read_text()
    for name, targets in TARGETS.items():
        assert f"## {name}" in text
        for e in targets.values():
            ours = f"{format_value(e['ours'], e['scale'])} {e['unit']}".strip()
            row = table_row(e["label"], e["paper_text"], ours, format_target(e))
            assert row in text, row
    assert "| 0.0321 mm |" in text  # ex2: 3.21e-5 m shown in mm
    assert "≤ 0.1 mm" in text
    assert "| 14.24 N |" in text
    assert "| 0.9–1.1 |" in text
    assert "| max \\|ξ\\| over the whole run (plant truth) |" in text  # pipes escaped


def test_report_states_unmet_targets_with_the_measurement(tmp_path):
    runs = tmp_path / "runs"
    _prepare(runs)
    text = write_report(runs, tmp_path / "r.md", reuse=True).read_text()
    assert "4 of 5 targets met." in text
    assert "**Target not met** — RMS of ξ1 − ξ1^p (plant truth): measured 0.25 mm" in text
    assert text.count("**NOT MET**") == 2  # summary row and the experiment's own table


def test_report_embeds_copied_figures_with_relative_paths(tmp_path):
    runs = tmp_path / "runs"
    _prepare(runs)
    out = write_report(runs, tmp_path / "docs" / "reproduction.md", reuse=True)
    text = out.read_text()
    for name in PAPER_SCENARIOS:
        rel = f"figures/{name}/fig_states.png"
        assert f"]({rel})" in text
        assert (out.parent / rel).stat().st_size > 0


def test_report_lists_the_plant_effects_and_ex4_segments(tmp_path):
    runs = tmp_path / "runs"
    _prepare(runs)
    text = write_report(runs, tmp_path / "r.md", reuse=True).read_text()
    assert "on (viscous ≤ 2 Nms/rad, Coulomb ≤ 4 Nm)" in text
    assert "0.5 N / 0.02 Nm" in text
    assert "100 Hz" in text
    assert "| D | 1 | 2 | SURFACE:cyl | 0.002 |" in text


@pytest.mark.parametrize(
    ("value", "scale", "text"),
    [(None, 1.0, "n/a"), (float("nan"), 1.0, "n/a"), (3, 1.0, "3"), (1.23456e-5, 1e3, "0.01235")],
)
def test_format_value_uses_four_significant_digits(value, scale, text):
    assert format_value(value, scale) == text

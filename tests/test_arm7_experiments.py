"""The paper's experiments on the built-in 7-joint arm (``vfix run paper-exN --robot vfix7``):
the same scenario files, the arm mounted by their ``[for_robot.vfix7]`` tables, judged against
the same targets as on the 6-joint arm (``vfix.report.targets``) from the PLANT log.

The five runs and their numbers are in docs/robot.md ("Paper experiments on the 7-joint arm");
here the shortest run with a hard fixture, Example 3 (14 s: the kinematic PFC (43), (45) on a
circle whose reference oscillates, 20 mm at 0.5 Hz), as in ``tests/test_paper_experiments.py``.
"""

from __future__ import annotations

import numpy as np

from vfix.report.summary import summarize
from vfix.scenarios import load_scenario


def _target(metrics: dict, key: str) -> float:
    entry = metrics["targets"][key]
    assert entry["met"], f"{key}: ours {entry['ours']} vs target {entry['target']}"
    return float(entry["ours"])


def test_ex3_on_the_seven_joint_arm_tracks_the_20mm_0p5Hz_reference_within_0p1mm_rms():
    built = load_scenario("paper-ex3").build(robot="vfix7")
    assert built.robot.nq == 7 and built.plant.nq == 7
    # mounted by the scenario's [for_robot.vfix7.robot] table: the base stands where it says
    base = built.robot.fk(built.q0, frame="base_link")[0]
    assert np.allclose(base, [1.274, -0.424, 0.5], atol=1e-12)
    log = built.simulate()
    assert np.all(np.isfinite(log.p_tcp))
    m = summarize(built, log)
    assert _target(m, "ex3_xi1_error_rms") <= 0.1e-3
    assert _target(m, "ex3_distance_max") <= 0.4e-3
    # the arm stays clear of its joint limits over the run (plant q)
    margin = np.min([built.robot.limit_margin(q) for q in log.q[::20]])
    assert margin > 0.0

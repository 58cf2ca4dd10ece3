"""Every row of Tables I and II is a built-in scenario file that builds the row's fixture."""

from __future__ import annotations

import pytest

from vfix.control import DynamicPFC, DynamicSFC, KinematicPFC, KinematicSFC
from vfix.fixtures import table_rows
from vfix.fixtures.guidance import SensorlessController
from vfix.scenarios import builtin_scenario_names, load_scenario

LAWS = {
    ("path", "dynamic"): DynamicPFC,
    ("path", "kinematic"): KinematicPFC,
    ("surface", "dynamic"): DynamicSFC,
    ("surface", "kinematic"): KinematicSFC,
}


def test_there_is_one_builtin_scenario_per_table_row():
    names = set(builtin_scenario_names())
    rows = table_rows()
    assert len(rows) == 24
    assert {r.scenario for r in rows} <= names


@pytest.mark.parametrize("row", table_rows(), ids=lambda r: r.scenario)
def test_row_scenario_file_builds_the_rows_law_level_and_sensor_setting(row):
    built = load_scenario(row.scenario).build()
    ctrl = built.controller
    law = ctrl.inner if isinstance(ctrl, SensorlessController) else ctrl
    assert isinstance(law, LAWS[(row.manifold, row.law)])
    assert isinstance(ctrl, SensorlessController) == (not row.sensor)
    assert built.fixture.row == row
    assert built.plant.config.command_mode == ctrl.command_mode
    assert built.fixture.dynamic_manifold == row.dynamic_manifold

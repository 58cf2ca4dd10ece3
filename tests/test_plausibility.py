"""Plausibility before the first sample (vfix.scenarios.plausibility, issue 11): a surface
reference beyond the curvature and model/plant mismatches the laws cannot survive are refused
with the file, the key, the value and what to do (at most 400 characters)."""

from __future__ import annotations

import pytest

from vfix.errors import ScenarioError
from vfix.scenarios import load_scenario


def _refusal(name: str, edit) -> ScenarioError:
    sc = load_scenario(name)
    edit(sc.data)
    with pytest.raises(ScenarioError) as info:
        sc.build()
    msg = str(info.value)
    assert f"{name}.toml" in msg and len(msg) <= 400
    return info.value


def test_surface_reference_beyond_half_the_radius_of_curvature_is_refused():
    # the paper paraboloid has κ = 25 1/m at its vertex: 30 mm is 0.75 of the radius 40 mm
    def edit(d):
        d["fixture"]["deviation"]["amplitude"] = 0.03

    err = _refusal("table1-dynamic-hard-surface-dynamic", edit)
    assert err.key == "fixture.deviation" and "0.02 m" in str(err)  # what to keep it below
    # 10 mm (the built-in) is half of what is allowed
    load_scenario("table1-dynamic-hard-surface-dynamic").build()


def test_gravity_x10_is_refused_before_running():
    def edit(d):
        d["plant"]["gravity"] = [0.0, 0.0, -98.1]

    err = _refusal("table1-static-hard-path-dynamic", edit)
    assert err.key == "plant.gravity" and "-98.1" in str(err)


def test_a_payload_the_model_does_not_know_is_refused_beyond_2kg():
    def edit(d):
        d["plant"]["payload_mass"] = 1000.0

    err = _refusal("table1-static-hard-path-kinematic", edit)
    assert err.key == "plant.payload_mass" and "model_payload_mass" in str(err)

    def known(d):  # the same payload known to the model runs (if the drives can hold it)
        d["plant"]["payload_mass"] = 1.5

    sc = load_scenario("table1-static-hard-path-kinematic")
    known(sc.data)
    sc.build()

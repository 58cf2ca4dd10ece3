"""The scenario file layer names the file, the key and the reason of every error."""

from __future__ import annotations

import numpy as np
import pytest

from vfix.errors import ConfigurationError, ScenarioError
from vfix.scenarios import builtin_scenario_names, load_scenario
from vfix.scenarios.construct import construct
from vfix.scenarios.reader import Table


class _Thing:
    def __init__(self, radius: float, center=(0.0, 0.0, 0.0), *, label: str = "x") -> None:
        if radius <= 0:
            raise ConfigurationError(
                f"radius must be > 0, got {radius}", name="radius", value=radius
            )
        self.radius, self.center, self.label = radius, np.asarray(center), label


def test_reader_reports_file_key_and_value_of_a_bad_number():
    t = Table({"a": {"b": "fast"}}, "my.toml")
    with pytest.raises(
        ScenarioError, match=r"my\.toml: \[a\.b\] must be a finite number, got 'fast'"
    ):
        t.table("a").float("b")


def test_reader_rejects_unknown_keys_with_a_close_match_hint():
    t = Table({"duraton": 3.0}, "my.toml")
    t.float("duration", 1.0)
    with pytest.raises(ScenarioError, match="did you mean 'duration'"):
        t.finish()


def test_reader_choices_suggest_the_closest_allowed_value():
    t = Table({"level": "hrad"}, "f.toml")
    with pytest.raises(ScenarioError, match="did you mean 'hard'"):
        t.str("level", choices=("hard", "soft"))


def test_reader_vector_checks_length():
    t = Table({"p": [1.0, 2.0]}, "f.toml")
    with pytest.raises(ScenarioError, match=r"\[p\] must be 3 numbers"):
        t.vector("p", 3)


def test_construct_passes_keys_as_keyword_arguments_and_converts_lists():
    thing = construct(_Thing, Table({"type": "t", "radius": 2.0, "center": [1, 2, 3]}, "f"))
    assert thing.radius == 2.0
    assert np.array_equal(thing.center, [1.0, 2.0, 3.0])


def test_construct_rejects_a_key_that_is_not_a_parameter():
    with pytest.raises(
        ScenarioError, match=r"\[m\.radios\] is not a parameter .*did you mean 'radius'"
    ):
        construct(_Thing, Table({"radios": 1.0}, "f", "m"))


def test_construct_reports_a_missing_required_parameter():
    with pytest.raises(ScenarioError, match=r"\[m\.radius\] is required"):
        construct(_Thing, Table({"label": "y"}, "f", "m"))


def test_construct_wraps_constructor_errors_with_the_key():
    with pytest.raises(ScenarioError, match=r"f: \[m\.radius\] radius must be > 0, got -1"):
        construct(_Thing, Table({"radius": -1.0}, "f", "m"))


def test_unknown_builtin_name_lists_the_builtins_and_suggests_one():
    with pytest.raises(ScenarioError, match="did you mean 'paper-ex4'"):
        load_scenario("paper-ex5")


def test_invalid_toml_is_reported_with_the_file(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("duration = = 3\n")
    with pytest.raises(ScenarioError, match=r"bad\.toml: not valid TOML"):
        load_scenario(f)


def test_bad_kind_is_rejected(tmp_path):
    f = tmp_path / "k.toml"
    f.write_text('kind = "guidence"\nduration = 1.0\n')
    with pytest.raises(ScenarioError, match=r"\[kind\] must be one of"):
        load_scenario(f)


def test_the_five_paper_scenarios_are_builtin():
    names = builtin_scenario_names()
    for n in ("paper-sec4", "paper-ex1", "paper-ex2", "paper-ex3", "paper-ex4"):
        assert n in names
        assert load_scenario(n).data["experiment"] == n.split("-")[1]


def test_seed_override_replaces_the_files_seed():
    built = load_scenario("paper-ex1").build(seed=7)
    assert built.seed == 7

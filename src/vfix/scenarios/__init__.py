"""Scenario files (TOML): robot, plant, fixture, operator and duration in one document."""

from vfix._lazy import lazy_exports

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        "Scenario": ".scenario",
        "BuiltScenario": ".scenario",
        "load_scenario": ".scenario",
        "builtin_scenario_names": ".scenario",
        "run_scenario": ".run",
        "run_comparison": ".compare",
        "write_report": ".reproduce",
    },
)

"""Scenario files (TOML): robot, plant, fixture, operator and duration in one document, and
running them: one run with its outputs (:mod:`.run`), the paper runs of the reproduction report
(:mod:`.reproduce`), a fixture against the baselines (:mod:`.compare`), and the closed-loop
set-ups built in code that tests and tools share (:mod:`.setups`)."""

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

"""Moved: the side-by-side comparison of a scenario's fixture with the baselines is
:mod:`vfix.scenarios.compare` since the layering of issue 12 (baselines import nothing above
control, geometry and robot). Importing the old location names the new one."""

raise ImportError(
    "vfix.baselines.compare moved to vfix.scenarios.compare: use "
    "'from vfix.scenarios.compare import compare' (same functions and arguments; the command "
    "line is unchanged: vfix compare)"
)

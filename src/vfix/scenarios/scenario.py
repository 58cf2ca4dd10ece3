"""Scenario files: one TOML file declares robot, plant, fixture, operator and duration.

The format is documented in ``docs/scenarios.md``; the built-in scenarios live in
``vfix/scenarios/builtin/*.toml`` and are listed by ``vfix scenarios``. A scenario is loaded
(parsed and its top level checked) by :func:`load_scenario` and turned into live objects by
:meth:`Scenario.build`, which validates every key and raises :class:`vfix.errors.ScenarioError`
naming the file, the key and the reason.
"""

from __future__ import annotations

import logging
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from vfix.errors import ScenarioError, VfixError
from vfix.scenarios.reader import Table

__all__ = [
    "BuiltScenario",
    "Scenario",
    "builtin_scenario_names",
    "load_scenario",
]

logger = logging.getLogger(__name__)

KINDS = ("guidance", "forbidden_region")
MAX_FILE_BYTES = 4 * 2**20
"""Largest scenario file read [bytes]."""
MAX_DEPTH = 10
"""Deepest nesting of tables and arrays in a scenario file (the built-in ones use at most 6)."""


def _depth(value: Any) -> int:
    """Nesting depth of tables/arrays (iterative: no recursion limit)."""
    deepest = 0
    stack = [(value, 0)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, dict):
            stack.extend((x, d + 1) for x in v.values())
        elif isinstance(v, list):
            stack.extend((x, d + 1) for x in v)
        else:
            deepest = max(deepest, d)
            continue
        deepest = max(deepest, d + 1) if not v else deepest
    return deepest


def _builtin_dir() -> Path:
    return Path(str(resources.files("vfix.scenarios") / "builtin"))


def builtin_scenario_names() -> list[str]:
    """Names of the built-in scenarios (file stems in ``vfix/scenarios/builtin``)."""
    return sorted(p.stem for p in _builtin_dir().glob("*.toml"))


@dataclass
class Scenario:
    """A parsed scenario file (not yet built).

    Attributes:
        name: scenario name (file stem unless ``name`` is set in the file).
        file: the file it came from.
        data: the parsed TOML document.
    """

    name: str
    file: Path
    data: dict[str, Any]

    @property
    def title(self) -> str:
        return str(self.data.get("title", self.name))

    @property
    def description(self) -> str:
        return str(self.data.get("description", "")).strip()

    @property
    def kind(self) -> str:
        return str(self.data.get("kind", "guidance"))

    def build(self, seed: int | None = None, robot: str | None = None) -> BuiltScenario:
        """Create robot, plant, controller and operator. ``seed`` overrides the file's;
        ``robot`` (a built-in arm name, ``vfix run --robot``) the file's arm
        (:func:`vfix.scenarios.robots.select_robot`)."""
        return _build(self, seed, robot)


@dataclass
class BuiltScenario:
    """Live objects of a scenario, ready for :func:`vfix.sim.run`."""

    scenario: Scenario
    robot: Any
    plant: Any
    controller: Any
    operator: Any
    duration: float
    seed: int
    q0: np.ndarray
    manifolds: list[Any] = field(default_factory=list)
    region: Any = None
    fixture: Any = None
    analysis: dict[str, Any] = field(default_factory=dict)
    supervisor: Any = None

    @property
    def loop_controller(self) -> Any:
        """What ``vfix run`` puts in the loop: the supervised controller (``[supervisor]``,
        on by default), or the law itself if the scenario opts out."""
        return self.supervisor if self.supervisor is not None else self.controller

    @property
    def name(self) -> str:
        return self.scenario.name

    def simulate(self, progress: Any = None) -> Any:
        """Run the closed loop as ``vfix run`` does: :func:`vfix.sim.run` of the plant, the
        :attr:`loop_controller` and the operator over the scenario's duration [s].

        Args:
            progress: optional ``callable(fraction)`` with the simulated fraction in [0, 1].

        Returns:
            The :class:`vfix.sim.SimLog` of the run (with a ``link_push`` operator: its applied
            wrench ``link_wrench_<body>``, :func:`vfix.sim.operators.link_push.log_link_pushes`).
        """
        from vfix.sim import run
        from vfix.sim.operators.link_push import log_link_pushes

        log = run(
            self.plant,
            self.loop_controller,
            self.operator,
            self.duration,
            robot=self.robot,
            progress=progress,
        )
        log_link_pushes(self.operator, log)  # a link push's applied wrench (link_wrench_<body>)
        return log


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name (``"paper-ex4"``) or a scenario file by path."""
    text = str(name_or_path)
    path = Path(text)
    if not (path.suffix == ".toml" or path.is_file()):
        path = _builtin_dir() / f"{text}.toml"
        if not path.is_file():
            names = builtin_scenario_names()
            import difflib

            hint = difflib.get_close_matches(text, names, n=1)
            more = f"; did you mean {hint[0]!r}?" if hint else ""
            raise ScenarioError(
                f"no built-in scenario {text!r} and no such file{more} "
                f"(built-in: {', '.join(names)})",
                file=text,
            )
    if not path.is_file():
        raise ScenarioError("scenario file not found", file=str(path))
    try:
        with path.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(f"cannot read the file: {exc.strerror or exc}", file=str(path)) from exc
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(
            f"is larger than {MAX_FILE_BYTES // 2**20} MiB: not a scenario file", file=str(path)
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"is not UTF-8 text (byte {exc.start}: {raw[exc.start : exc.start + 4]!r}); save it "
            "as UTF-8",
            file=str(path),
        ) from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"not valid TOML: {exc}", file=str(path)) from exc
    except RecursionError as exc:
        raise ScenarioError(
            "nests arrays or tables too deeply to be a scenario file", file=str(path)
        ) from exc
    depth = _depth(data)
    if depth > MAX_DEPTH:
        raise ScenarioError(
            f"nests arrays or tables {depth} levels deep (at most {MAX_DEPTH}): not a "
            "scenario file",
            file=str(path),
        )
    for key, limit in (("name", 100), ("title", 200), ("description", 5000)):
        value = data.get(key, "")
        if not isinstance(value, str):
            raise ScenarioError(f"must be a string, got {value!r}", file=str(path), key=key)
        if len(value) > limit:
            raise ScenarioError(
                f"is {len(value)} characters long, at most {limit} are allowed",
                file=str(path),
                key=key,
            )
    name = data.get("name", path.stem)
    kind = data.get("kind", "guidance")
    if kind not in KINDS:
        raise ScenarioError(
            f"must be one of {list(KINDS)}, got {kind!r}", file=str(path), key="kind"
        )
    return Scenario(name=name, file=path, data=data)


# ---------------------------------------------------------------------------------- building
def _build(sc: Scenario, seed_override: int | None, robot: str | None = None) -> BuiltScenario:
    """:func:`_build_objects`, with every vfix error re-raised as a ScenarioError naming the
    file (an object that refuses its arguments after construction, an IK failure, ...)."""
    if seed_override is not None and (
        isinstance(seed_override, bool) or not isinstance(seed_override, int) or seed_override < 0
    ):
        raise ScenarioError(
            f"seed override must be an integer >= 0, got {seed_override!r}",
            file=str(sc.file),
            key="seed",
        )
    try:
        return _build_objects(sc, seed_override, robot)
    except ScenarioError:
        raise
    except VfixError as exc:
        raise ScenarioError(
            f"{type(exc).__name__}: {exc}",
            file=str(sc.file),
            key=getattr(exc, "name", None),
            value=getattr(exc, "value", None),
        ) from exc


class _Law(NamedTuple):
    """What :func:`_build_law` builds: the scenario's robot and controller at its start
    configuration, and the tables the rest of the build reads."""

    top: Table
    duration: float
    seed: int
    analysis: dict
    robot: Any
    plant_table: Table
    manifolds: list
    fixture: Any
    region: Any
    controller: Any
    q0: np.ndarray


def build_controller(
    sc: Scenario, seed: int | None = None, robot: str | None = None
) -> tuple[Any, Any, np.ndarray]:
    """The scenario's robot, its controller (unsupervised) and the start configuration q0 (n,)
    [rad], built as :meth:`Scenario.build` builds them, without plant, operator, supervisor and
    plausibility check: what compiling the control kernels ahead needs
    (:mod:`vfix.scenarios.compile_ahead`)."""
    law = _build_law(sc, seed, robot)
    return law.robot, law.controller, law.q0


def _build_law(sc: Scenario, seed_override: int | None, robot_name: str | None = None) -> _Law:
    from vfix.scenarios import factories as fx
    from vfix.scenarios.robots import select_robot

    top = Table(select_robot(sc.data, robot_name, str(sc.file)), str(sc.file))
    file_robot = top.raw("_file_robot", None)
    top.str("name", sc.name)
    top.str("title", sc.name)
    top.str("description", "")
    kind = top.str("kind", "guidance", choices=KINDS)
    top.str("experiment", None)
    duration = top.float("duration", min=0.0, strict_min=True)
    seed = top.int("seed", 0, min=0)
    if seed_override is not None:
        seed = int(seed_override)
    analysis = top.raw("analysis", {})
    if not isinstance(analysis, dict):
        raise top.error("analysis", f"must be a table, got {analysis!r}", analysis)

    robot, start = fx.build_robot(top.table("robot"), sc.file)
    plant_table = top.table("plant", None) if "plant" in top else Table({}, str(sc.file), "plant")
    manifold_tables = top.tables("manifold")
    manifolds = [fx.build_manifold(t) for t in manifold_tables]
    if not manifolds:
        raise top.error("manifold", "at least one [[manifold]] table is required")

    null_space = fx.build_null_space(
        top.table("null_space", None) if "null_space" in top else None,
        start["rest_posture"],
        robot,
        switched=file_robot is not None,
    )
    fixture = region = None
    if kind == "guidance":
        if len(manifolds) != 1:
            raise top.error(
                "manifold", f"a guidance fixture takes one manifold, got {len(manifolds)}"
            )
        fixture_table = top.table("fixture")
        fixture, controller = fx.build_guidance(
            fixture_table, manifolds[0], robot, plant_table, null_space
        )
    else:
        region_table = (
            top.table("region", None) if "region" in top else Table({}, str(sc.file), "region")
        )
        region, controller = fx.build_forbidden_region(
            region_table, manifold_tables, manifolds, robot, plant_table
        )
    q0 = fx.start_configuration(robot, start, top, file_robot)
    return _Law(
        top,
        duration,
        seed,
        analysis,
        robot,
        plant_table,
        manifolds,
        fixture,
        region,
        controller,
        q0,
    )


def build_dry(
    sc: Scenario, stand_in: Any, seed: int | None = None, robot: str | None = None
) -> BuiltScenario:
    """The scenario as :meth:`Scenario.build` builds it, but with its law replaced by
    ``stand_in(law)`` (also inside the supervisor) and without the plausibility check: a
    first run's dry loop that compiles the plant's, supervisor's and runner's kernels
    (:mod:`vfix.scenarios.compile_ahead`)."""
    return _build_objects(sc, seed, robot, stand_in=stand_in)


def _build_objects(
    sc: Scenario,
    seed_override: int | None,
    robot_name: str | None = None,
    *,
    stand_in: Any = None,
) -> BuiltScenario:
    from vfix.scenarios import factories as fx

    law = _build_law(sc, seed_override, robot_name)
    top, robot, region, manifolds = law.top, law.robot, law.region, law.manifolds
    controller = law.controller if stand_in is None else stand_in(law.controller)
    seed, plant_table, q0 = law.seed, law.plant_table, law.q0
    plant = fx.build_plant(plant_table, robot, controller.command_mode, seed)
    operator = fx.build_operators(
        top.tables("operator"), manifolds, region, seed, plant.config.dt, plant=plant
    )
    supervisor = fx.build_supervisor(
        top.table("supervisor", None) if "supervisor" in top else None,
        str(sc.file),
        controller,
        robot,
        plant,
    )
    top.finish()
    plant.reset(q0)
    built = BuiltScenario(
        scenario=sc,
        robot=robot,
        plant=plant,
        controller=controller,
        operator=operator,
        duration=law.duration,
        seed=seed,
        q0=q0,
        manifolds=manifolds,
        region=region,
        fixture=law.fixture,
        analysis=dict(law.analysis),
        supervisor=supervisor,
    )
    if stand_in is None:
        from vfix.scenarios.plausibility import check_scenario

        check_scenario(built)
    return built

"""One campaign trial: draw, write the scenario text, build and run it the way ``vfix run`` does.

:func:`run_trial` is the single code path of a trial on every backend (in-process, process
pool, Ray). It makes the trial's scenario document (:meth:`CampaignSpec.trial_document`),
writes it as a TOML file, loads that file with :func:`vfix.scenarios.load_scenario` (the
reader of ``vfix run FILE``) and builds the scenario from it, so the scenario file written for
a trial (:func:`trial_scenario_text`) is exactly what ran; then it
simulates with :func:`vfix.sim.run`, judges the run with the health checks of ``vfix run``
(:func:`vfix.report.health.assess_run`) and summarizes it with
:func:`vfix.report.summary.summarize`, like ``vfix run``. Every exception of the trial is
caught and recorded in the result's ``status``/``reason``: one bad trial never ends a campaign.

Statuses: ``"ok"`` (the headline figure is finite and within the bound), ``"violation"``
(finite, above the bound), ``"nonfinite"`` (NaN/inf or not measured), ``"failed"`` (the run
raised, e.g. the plant diverged: :class:`vfix.errors.SimulationError`, or it failed a health
check of ``vfix run``: limits, TCP speed, supervisor latch; the reason says which) or
``"invalid"`` (the drawn scenario was rejected while building).
"""

from __future__ import annotations

import math
import tempfile
import time
import tomllib
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vfix.campaign.spec import CampaignSpec
from vfix.campaign.toml_writer import dumps

__all__ = [
    "FAILURE_STATUSES",
    "METRIC_CANDIDATES",
    "TrialTask",
    "lookup_metric",
    "resolve_bound",
    "run_trial",
    "trial_scenario_text",
]

METRIC_CANDIDATES: dict[str, tuple[str, ...]] = {
    "forbidden_region": ("penetration_max", "headline.penetration_max"),
    "guidance": ("guidance_distance_max", "deviation_max", "headline.xi_max"),
}
"""Default headline figure per scenario kind: the first of these names ``metrics.json`` has."""

FAILURE_STATUSES = ("failed", "nonfinite", "invalid", "aborted", "error")
"""Statuses that count as failures (``"violation"`` is counted separately)."""

# scalar metrics recorded per trial besides the headline figure (when present)
_RECORDED = (
    "penetration_max", "penetration_face_max", "min_signed_distance", "time_in_forbidden",
    "region_unbounded_time",
    "deviation_max", "deviation_rms", "guidance_distance_max", "xi_tracking_error_max",
    "orientation_error_max", "peak_operator_force", "peak_command", "peak_tcp_speed",
    "infeasible_samples", "mode_switches",
)  # fmt: skip


@dataclass(frozen=True)
class TrialTask:
    """Everything a worker needs for one trial (picklable).

    Attributes:
        base: the parsed base scenario document.
        file: the base scenario's file (relative paths in it resolve against its directory).
        spec: the campaign.
        trial: trial index k >= 0.
        metric: headline figure name (None: :data:`METRIC_CANDIDATES` of the scenario kind).
        robot_friction: (viscous (6,), coulomb (6,)) of the controller's model (friction.scale).
    """

    base: dict[str, Any]
    file: str
    spec: CampaignSpec
    trial: int
    metric: str | None = None
    robot_friction: Any = None


def trial_scenario_text(task: TrialTask) -> tuple[str, dict[str, Any]]:
    """The TOML text of the trial's scenario and its drawn values.

    The file runs with ``vfix run`` from any directory: a relative robot ``file`` is made
    absolute against the base scenario's directory.
    """
    doc, drawn = task.spec.trial_document(task.base, task.trial, robot_friction=task.robot_friction)
    base_name = str(task.base.get("name", Path(task.file).stem))
    doc["name"] = f"{base_name}-trial-{task.trial:05d}"
    robot = doc.get("robot", {})
    f = robot.get("file")
    if isinstance(f, str) and not Path(f).is_absolute():
        robot["file"] = str((Path(task.file).parent / f).resolve())
    header = (
        f"vfix campaign trial {task.trial} of {base_name} (campaign seed {task.spec.seed}, "
        f"trial seed {doc['seed']}).\nRerun with: vfix run <this file>\n"
        f"drawn: {_compact(drawn)}"
    )
    return dumps(doc, header=header), drawn


def _compact(drawn: dict[str, Any]) -> str:
    def fmt(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.6g}"
        if isinstance(v, list):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        return str(v)

    return ", ".join(f"{k}={fmt(v)}" for k, v in drawn.items())


def lookup_metric(metrics: dict[str, Any], name: str) -> Any:
    """``metrics[name]`` for a dotted name (``"headline.penetration_max"``); a plain name not
    at the top level is also looked up in ``metrics["headline"]``. None if absent."""
    node: Any = metrics
    for part in name.split("."):
        if not isinstance(node, dict) or part not in node:
            node = None
            break
        node = node[part]
    if node is None and "." not in name:
        node = (metrics.get("headline") or {}).get(name)
    return node


def default_metric(kind: str, metrics: dict[str, Any]) -> str:
    """The first name of :data:`METRIC_CANDIDATES` for ``kind`` that ``metrics`` has."""
    names = METRIC_CANDIDATES.get(kind, METRIC_CANDIDATES["guidance"])
    for n in names:
        if lookup_metric(metrics, n) is not None:
            return n
    return names[0]


def resolve_bound(spec: CampaignSpec, metric: str, metrics: dict[str, Any]) -> float | None:
    """The fixture's bound on ``metric``: ``campaign.bound``, else the ``<=`` target of the
    scenario's ``targets`` whose key ends with the metric's name (e.g. Example 4's
    ``ex4_penetration_max`` = 0.05 mm), else None."""
    if spec.bound is not None:
        return spec.bound
    leaf = metric.split(".")[-1]
    for key, entry in (metrics.get("targets") or {}).items():
        if (
            isinstance(entry, dict)
            and key.endswith(leaf)
            and entry.get("relation") == "<="
            and isinstance(entry.get("target"), int | float)
        ):
            return float(entry["target"])
    return None


def _scalar(v: Any) -> float | None:
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, int | float):
        return float(v)
    return None


def _figures(metrics: dict[str, Any], metric: str) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for key in _RECORDED:
        if key in metrics:
            out[key] = _scalar(metrics[key])
    for key, v in (metrics.get("headline") or {}).items():
        s = _scalar(v)
        if s is not None:
            out[f"headline.{key}"] = s
    value = lookup_metric(metrics, metric)
    out[metric] = _scalar(value)
    return out


def run_trial(task: TrialTask, out_dir: str | Path | None = None, keep: bool = False) -> dict:
    """Run one trial; never raises for a failure of the trial itself.

    Args:
        task: the trial.
        out_dir: if given, also write the run's ``log.npz``, ``metrics.json`` and figures
            there (:func:`vfix.report.summary.write_outputs`, as ``vfix run`` does).
        keep: also return the live objects as ``result["_built"]`` and ``result["_log"]``
            (in-process use only; not picklable).

    Returns:
        A JSON-friendly dict: ``trial``, ``seed``, ``point`` (sweep point or None),
        ``status``, ``reason``, ``metric`` (name), ``value`` (the headline figure or None),
        ``bound``, ``figures`` {name: value}, ``drawn`` {name: value}, ``wall_s`` (in-worker
        time [s]) and ``sim_s`` (simulated time [s]).
    """
    from vfix.errors import VfixError
    from vfix.report.summary import summarize, write_outputs
    from vfix.scenarios.scenario import load_scenario

    wall = time.perf_counter()
    result: dict[str, Any] = {
        "trial": int(task.trial),
        "seed": None,
        "point": task.spec.point_of(task.trial),
        "status": "invalid",
        "reason": "",
        "metric": task.metric,
        "value": None,
        "bound": task.spec.bound,
        "figures": {},
        "drawn": {},
        "wall_s": 0.0,
        "sim_s": 0.0,
    }
    stage = "drawing the trial's parameters"
    built = log = None
    try:
        text, drawn = trial_scenario_text(task)
        result["drawn"] = drawn
        result["seed"] = int(tomllib.loads(text)["seed"])
        stage = "building the scenario"
        # the file is read back by the reader of `vfix run FILE` (its checks included)
        with tempfile.TemporaryDirectory(prefix="vfix-trial-") as tmp:
            path = Path(tmp) / f"trial-{task.trial:05d}.toml"
            path.write_text(text)
            sc = load_scenario(path)
        built = sc.build()
        stage = "simulating"
        try:
            # supervised like `vfix run` ([supervisor], on by default)
            log = built.simulate()
        except VfixError as exc:
            result["status"] = "failed"
            result["reason"] = f"{type(exc).__name__}: {exc}"
            partial = getattr(exc, "log", None)
            if partial is not None and len(partial.t) > 1:
                try:
                    m = summarize(built, partial)
                    name = task.metric or default_metric(sc.kind, m)
                    result["metric"] = name
                    result["figures"] = _figures(m, name)
                    result["sim_s"] = float(len(partial.t) * partial.dt)
                except Exception:
                    pass
            return result
        stage = "summarizing"
        metrics = _judged_summary(built, log)
        result["sim_s"] = float(built.duration)
        name = task.metric or default_metric(sc.kind, metrics)
        result["metric"] = name
        figures = _figures(metrics, name)
        result["figures"] = figures
        value = figures.get(name)
        bound = resolve_bound(task.spec, name, metrics)
        result["bound"] = bound
        own = metrics.get("status")
        finite = value is not None and math.isfinite(value)
        if finite:
            # a completed run has a measured figure even if it failed a health check
            result["value"] = value
        if isinstance(own, str) and own != "ok":
            result["status"] = own
            result["reason"] = str(metrics.get("reason", ""))
        elif not finite:
            result["status"] = "nonfinite"
            result["reason"] = f"{name} = {value!r} (not measured or not finite)"
        elif bound is not None and value > bound:
            result["status"] = "violation"
            result["reason"] = f"{name} = {value:.6g} > bound {bound:.6g}"
        else:
            result["status"] = "ok"
        if out_dir is not None:
            stage = "writing the outputs"
            out = Path(out_dir)
            out.mkdir(parents=True, exist_ok=True)
            (out / "scenario.toml").write_text(text)
            write_outputs(built, log, metrics, out, figures=True)
        return result
    except Exception as exc:
        if stage not in ("drawing the trial's parameters", "building the scenario"):
            result["status"] = "failed"
        result["reason"] = f"{type(exc).__name__} while {stage}: {exc}"
        if not isinstance(exc, VfixError):
            result["traceback"] = traceback.format_exc(limit=8)
        return result
    finally:
        result["wall_s"] = time.perf_counter() - wall
        if keep:
            result["_built"] = built
            result["_log"] = log


def _judged_summary(built: Any, log: Any) -> dict[str, Any]:
    """``summarize`` plus the health judgement of ``vfix run`` (``status``/``reason``).

    The same checks as ``vfix run`` (:func:`vfix.report.health.
    assess_built_run`: non-finite state, velocity/torque limits, TCP speed, supervisor latch),
    so a trial that ``vfix run`` calls failed is a failed trial here.
    """
    from vfix.report.health import assess_built_run
    from vfix.report.summary import summarize

    failures = assess_built_run(built, log)
    metrics = summarize(built, log)
    metrics["status"] = "failed" if failures else "ok"
    metrics["reason"] = "; ".join(f"{f.check}: {f.message}" for f in failures)
    metrics["failures"] = [f.as_dict() for f in failures]
    return metrics


def run_trial_remote(task: TrialTask) -> dict:
    """:func:`run_trial` for pool/Ray workers (module-level, so it pickles by reference)."""
    return run_trial(task)

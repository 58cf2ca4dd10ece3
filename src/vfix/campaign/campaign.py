"""Run a campaign: many randomized trials (or a sweep) of one scenario, resumable, with outputs.

:func:`run_campaign` is what ``vfix campaign`` calls. Output directory layout::

    DIR/campaign.json      what the directory holds (scenario, campaign table, fingerprint)
    DIR/trials.jsonl       one JSON result per finished trial, appended as trials finish
                           (the resume record: a rerun skips the trials found here)
    DIR/trials.csv         one row per trial: trial, seed, point, status, reason, the headline
                           figure, the other figures, the drawn values (or trials.parquet)
    DIR/summary.json       worst, p99, p95, median, failure and violation counts, throughput
    DIR/histogram.png      the headline figure over the trials, with the fixture's bound
    DIR/worst_timeseries.png   the worst trial's headline signal and operator force over time
    DIR/worst/trial-KKKKK.toml the worst trials as scenario files (``vfix run`` reproduces them)
    DIR/worst/trial-KKKKK/     the worst trial rerun: log.npz, metrics.json, its figures
    DIR/failed/trial-KKKKK.toml  failed trials as scenario files
"""

from __future__ import annotations

import copy
import csv
import json
import logging
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from vfix.campaign.backends import run_tasks
from vfix.campaign.spec import CampaignSpec, load_campaign_spec
from vfix.campaign.trial import (
    FAILURE_STATUSES,
    TrialTask,
    run_trial,
    trial_scenario_text,
)
from vfix.errors import ConfigurationError, MissingDependency, ScenarioError

__all__ = ["CampaignProgress", "load_results", "rerun_trial", "run_campaign", "write_outputs"]

logger = logging.getLogger(__name__)

FINAL_STATUSES = ("ok", "violation", "failed", "nonfinite", "invalid", "aborted")
"""Statuses of finished trials (not rerun on resume); ``"error"`` (a dead worker) is retried."""


class CampaignProgress:
    """What ``progress`` callbacks receive: counts and the running worst case."""

    def __init__(self, total: int, metric: str | None) -> None:
        self.total = total
        self.done = 0
        self.failures = 0
        self.violations = 0
        self.metric = metric
        self.worst: float | None = None
        self.worst_trial: int | None = None

    def add(self, r: dict[str, Any]) -> None:
        self.done += 1
        if r["status"] in FAILURE_STATUSES:
            self.failures += 1
        if r["status"] == "violation":
            self.violations += 1
        v = r.get("value")
        if v is not None and (self.worst is None or v > self.worst):
            self.worst, self.worst_trial = float(v), int(r["trial"])
        if r.get("metric"):
            self.metric = r["metric"]


def _robot_friction(base: dict[str, Any], file: str, spec: CampaignSpec) -> Any:
    """The controller model's joint friction, for ``friction.scale`` (None if not needed)."""
    if "scale" not in spec.data.get("friction", {}):
        return None
    plant = base.get("plant", {})
    if "viscous" in plant and "coulomb" in plant:
        return None
    from vfix.scenarios.factories import build_robot
    from vfix.scenarios.reader import Table

    robot_table = copy.deepcopy(base.get("robot", {}))
    robot, _ = build_robot(Table(robot_table, file, "robot"), Path(file))
    fr = robot.friction
    return ([float(x) for x in fr.viscous], [float(x) for x in fr.coulomb])


def load_results(out_dir: str | Path) -> dict[int, dict[str, Any]]:
    """The recorded results of a campaign directory, {trial: result} (last record wins)."""
    path = Path(out_dir) / "trials.jsonl"
    results: dict[int, dict[str, Any]] = {}
    if not path.is_file():
        return results
    for line in path.read_text().splitlines():
        line = line.strip()
        if not line:
            continue
        try:
            r = json.loads(line)
        except json.JSONDecodeError:  # a line cut short by an interrupted run
            continue
        results[int(r["trial"])] = r
    return results


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items() if not str(k).startswith("_")}
    if isinstance(obj, list | tuple):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, np.generic):
        return _json_safe(obj.item())
    return obj


def run_campaign(
    scenario: str | Path,
    out: str | Path,
    *,
    trials: int | None = None,
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    seed: int | None = None,
    campaign_file: str | Path | None = None,
    duration: float | None = None,
    metric: str | None = None,
    worst: int | None = None,
    table_format: str = "csv",
    figures: bool = True,
    progress: Callable[[CampaignProgress], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) a campaign and write its outputs (module docstring).

    Args:
        scenario: built-in scenario name or scenario file (its ``[campaign]`` table declares the
            randomization unless ``campaign_file`` is given; docs/campaigns.md).
        out: output directory; a rerun with the same arguments resumes, running only the trials
            not yet recorded in ``out/trials.jsonl``.
        trials: number of trials N (trial indices 0..N−1); None: the campaign's ``trials``
            (a sweep: points × repeats). Raising N later extends a campaign.
        workers: parallel trials. backend: ``"local"`` (process pool) or ``"ray"``.
        address: Ray cluster address (None: a local Ray instance).
        seed: campaign seed (overrides the table's ``seed``).
        campaign_file: a separate campaign file.
        duration: simulated time per trial [s] (overrides ``campaign.duration``).
        metric: the headline figure's name in metrics.json (overrides ``campaign.metric``).
        worst: how many worst trials to write out (overrides ``campaign.worst``).
        table_format: ``"csv"`` or ``"parquet"`` (needs pyarrow).
        figures: write the histogram and the worst trial's rerun with its figures.
        progress: called with a :class:`CampaignProgress` after each finished trial.

    Returns:
        The summary dict (also ``out/summary.json``).

    Raises:
        ScenarioError: a bad scenario or campaign table, or ``out`` holds another campaign.
    """
    if table_format not in ("csv", "parquet"):
        raise ConfigurationError(
            f"table_format must be 'csv' or 'parquet', got {table_format!r}",
            name="table_format",
            value=table_format,
        )
    sc, spec, identity, task = _prepare(
        scenario, campaign_file, seed=seed, duration=duration, metric=metric, worst=worst
    )
    n = int(trials) if trials is not None else spec.default_trials()
    if n < 1:
        raise ConfigurationError(f"trials must be >= 1, got {n}", name="trials", value=n)
    outp = Path(out)
    outp.mkdir(parents=True, exist_ok=True)
    _check_identity(outp, identity)
    results = {k: r for k, r in load_results(outp).items() if r.get("status") in FINAL_STATUSES}
    todo = [k for k in range(n) if k not in results]
    state = CampaignProgress(n, spec.metric)
    for k in range(n):
        if k in results:
            state.add(results[k])
    if progress is not None:
        progress(state)
    log_path = outp / "trials.jsonl"
    wall = time.perf_counter()
    with log_path.open("a") as fh:

        def on_result(r: dict[str, Any]) -> None:
            fh.write(json.dumps(_json_safe(r)) + "\n")
            fh.flush()
            results[int(r["trial"])] = r
            state.add(r)
            if progress is not None:
                progress(state)

        run_tasks(
            (task(k) for k in todo), on_result, workers=workers, backend=backend, address=address
        )
    wall = time.perf_counter() - wall
    run_stats = {
        "backend": backend,
        "workers": workers,
        "address": address,
        "trials_run": len(todo),
        "wall_s": wall,
    }
    return write_outputs(
        outp, sc.name, spec, [results[k] for k in range(n) if k in results], task,
        run_stats=run_stats, table_format=table_format, figures=figures,
    )  # fmt: skip


def _prepare(
    scenario: str | Path,
    campaign_file: str | Path | None,
    *,
    seed: int | None,
    duration: float | None,
    metric: str | None,
    worst: int | None,
) -> tuple[Any, CampaignSpec, dict[str, Any], Callable[[int], TrialTask]]:
    """Scenario, campaign (with the command-line overrides), identity and the task factory."""
    from vfix.scenarios import load_scenario

    sc = load_scenario(scenario)
    spec = load_campaign_spec(sc.data, str(sc.file), campaign_file)
    if seed is not None:
        spec.seed = int(seed)
    if duration is not None:
        spec.duration = float(duration)
    if metric is not None:
        spec.metric = metric
    if worst is not None:
        spec.worst = int(worst)
    base = {k: v for k, v in sc.data.items() if k != "campaign"}
    identity = {
        "scenario": sc.name,
        "scenario_file": str(sc.file),
        "fingerprint": _fingerprint(base, spec),
        "campaign": spec.data,
        "seed": spec.seed,
        "duration": spec.duration,
        "metric": spec.metric,
    }
    friction = _robot_friction(base, str(sc.file), spec)

    def task(k: int) -> TrialTask:
        return TrialTask(base, str(sc.file), spec, k, spec.metric, friction)

    return sc, spec, identity, task


def rerun_trial(
    scenario: str | Path,
    out: str | Path,
    trial: int,
    *,
    seed: int | None = None,
    campaign_file: str | Path | None = None,
    duration: float | None = None,
    metric: str | None = None,
) -> dict[str, Any]:
    """Run trial ``trial`` of a campaign alone, in this process, with all of ``vfix run``'s
    outputs in ``out/trial-KKKKK/`` (``scenario.toml``, ``log.npz``, ``metrics.json``, figures).

    The trial is rebuilt from the campaign seed and its index only, so it is bit-for-bit the
    trial of the campaign; if ``out`` holds that campaign's record of the trial, the result's
    ``reproduced`` says whether the figures are identical.

    Raises:
        ScenarioError: ``out`` holds another campaign.
    """
    _, _, identity, task = _prepare(
        scenario, campaign_file, seed=seed, duration=duration, metric=metric, worst=None
    )
    outp = Path(out)
    path = outp / "campaign.json"
    old = json.loads(path.read_text()).get("fingerprint") if path.is_file() else None
    if old is not None and old != identity["fingerprint"]:
        raise ScenarioError(
            f"{outp} holds another campaign: give the same scenario, --campaign, --seed, "
            "--duration and --metric as for the campaign",
            file=str(path),
        )
    result = run_trial(task(int(trial)), out_dir=outp / f"trial-{int(trial):05d}")
    recorded = load_results(outp).get(int(trial))
    if recorded is not None:
        # the figures both runs have (a newer vfix may report more of them)
        a, b = recorded.get("figures") or {}, result.get("figures") or {}
        common = set(a) & set(b)
        result["reproduced"] = bool(common) and all(a[k] == b[k] for k in common)
    return result


def _fingerprint(base: dict[str, Any], spec: CampaignSpec) -> str:
    import hashlib

    text = json.dumps(
        {"base": base, "campaign": spec.data, "seed": spec.seed, "duration": spec.duration,
         "metric": spec.metric},
        sort_keys=True, default=str,
    )  # fmt: skip
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _check_identity(outp: Path, identity: dict[str, Any]) -> None:
    path = outp / "campaign.json"
    if path.is_file():
        old = json.loads(path.read_text())
        if old.get("fingerprint") != identity["fingerprint"]:
            raise ScenarioError(
                f"{outp} holds another campaign (scenario {old.get('scenario')!r}, seed "
                f"{old.get('seed')}, fingerprint {old.get('fingerprint')}; this one: "
                f"{identity['scenario']!r}, seed {identity['seed']}, {identity['fingerprint']}): "
                "choose a new --out, or delete the directory to start over",
                file=str(path),
            )
    path.write_text(json.dumps(_json_safe(identity), indent=2) + "\n")


def _flat(prefix: str, value: Any, row: dict[str, Any]) -> None:
    if isinstance(value, list) and all(isinstance(x, int | float) for x in value):
        for i, x in enumerate(value):
            row[f"{prefix}[{i}]"] = x
    elif isinstance(value, list | dict):
        row[prefix] = json.dumps(value)
    else:
        row[prefix] = value


def _rows(results: list[dict[str, Any]]) -> tuple[list[str], list[dict[str, Any]]]:
    rows = []
    for r in results:
        row: dict[str, Any] = {
            "trial": r["trial"], "seed": r.get("seed"), "point": r.get("point"),
            "status": r["status"], "reason": r.get("reason", ""), "metric": r.get("metric"),
            "value": r.get("value"), "bound": r.get("bound"), "wall_s": r.get("wall_s"),
        }  # fmt: skip
        for k, v in (r.get("figures") or {}).items():
            row[f"figure.{k}"] = v
        for k, v in (r.get("drawn") or {}).items():
            _flat(f"drawn.{k}", v, row)
        rows.append(row)
    columns: list[str] = []
    for row in rows:
        for k in row:
            if k not in columns:
                columns.append(k)
    return columns, rows


def _write_table(outp: Path, results: list[dict[str, Any]], table_format: str) -> Path:
    columns, rows = _rows(results)
    if table_format == "parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError as exc:
            raise MissingDependency(
                "Parquet output needs pyarrow: pip install pyarrow (or use the CSV table)"
            ) from exc
        cols = {c: [row.get(c) for row in rows] for c in columns}
        path = outp / "trials.parquet"
        pq.write_table(pa.table(cols), path)
        return path
    path = outp / "trials.csv"
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns)
        w.writeheader()
        for row in rows:
            w.writerow({k: ("" if v is None else v) for k, v in row.items()})
    return path


def _stats(values: np.ndarray) -> dict[str, float | None]:
    if values.size == 0:
        return {"worst": None, "p99": None, "p95": None, "median": None, "mean": None}
    return {
        "worst": float(np.max(values)),
        "p99": float(np.percentile(values, 99.0)),
        "p95": float(np.percentile(values, 95.0)),
        "median": float(np.median(values)),
        "mean": float(np.mean(values)),
    }


def write_outputs(
    outp: Path,
    name: str,
    spec: CampaignSpec,
    results: list[dict[str, Any]],
    task: Callable[[int], TrialTask],
    *,
    run_stats: dict[str, Any],
    table_format: str = "csv",
    figures: bool = True,
) -> dict[str, Any]:
    """Write the trial table, summary.json, the figures and the worst/failed scenario files."""
    table = _write_table(outp, results, table_format)
    # every completed run's figure (a health-check failure included); runs that raised have none
    measured = [r for r in results if r.get("value") is not None]
    values = np.array([float(r["value"]) for r in measured])
    counts: dict[str, int] = {}
    for r in results:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    metric = next((r["metric"] for r in results if r.get("metric")), spec.metric)
    bound = next((r["bound"] for r in results if r.get("bound") is not None), spec.bound)
    ranked = sorted(measured, key=lambda r: -float(r["value"]))
    wall = float(run_stats.get("wall_s", 0.0))
    ran = int(run_stats.get("trials_run", 0))
    trial_walls = [float(r.get("wall_s") or 0.0) for r in results]
    summary: dict[str, Any] = {
        "scenario": name,
        "metric": metric,
        "bound": bound,
        "trials": len(results),
        "status_counts": counts,
        "failures": sum(counts.get(s, 0) for s in FAILURE_STATUSES),
        "violations": counts.get("violation", 0),
        **_stats(values),
        "worst_trial": ranked[0]["trial"] if ranked else None,
        "worst_seed": ranked[0]["seed"] if ranked else None,
        "worst_trials": [
            {"trial": r["trial"], "seed": r["seed"], "value": r["value"], "status": r["status"]}
            for r in ranked[: max(spec.worst, 1)]
        ],
        "failed_trials": [
            {"trial": r["trial"], "status": r["status"], "reason": r.get("reason", "")}
            for r in results
            if r["status"] in FAILURE_STATUSES
        ][:50],
        "campaign_seed": spec.seed,
        "duration": spec.duration,
        "run": {
            **run_stats,
            "trials_per_minute": 60.0 * ran / wall if wall > 0 and ran else None,
            "mean_trial_wall_s": float(np.mean(trial_walls)) if trial_walls else None,
            "overhead_per_trial_s": (
                wall * int(run_stats.get("workers", 1)) / ran - float(np.mean(trial_walls))
                if wall > 0 and ran and trial_walls
                else None
            ),
        },
        "table": table.name,
    }
    if spec.points:
        summary["sweep"] = _sweep_table(spec, results)
    written_worst = _write_scenarios(outp / "worst", ranked[: spec.worst], task)
    failed = [r for r in results if r["status"] in FAILURE_STATUSES][: max(spec.worst, 1)]
    _write_scenarios(outp / "failed", failed, task)
    summary["worst_files"] = [str(p.relative_to(outp)) for p in written_worst]
    if figures:
        summary["figures"] = _figures(outp, summary, values, ranked, task)
    (outp / "summary.json").write_text(json.dumps(_json_safe(summary), indent=2) + "\n")
    return summary


def _sweep_table(spec: CampaignSpec, results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for i, point in enumerate(spec.points):
        rs = [r for r in results if r.get("point") == i]
        vals = np.array([float(r["value"]) for r in rs if r.get("value") is not None])
        out.append(
            {
                "point": i,
                "parameters": point,
                "trials": len(rs),
                "failures": sum(r["status"] in FAILURE_STATUSES for r in rs),
                "violations": sum(r["status"] == "violation" for r in rs),
                **_stats(vals),
            }
        )
    return out


def _write_scenarios(
    folder: Path, results: list[dict[str, Any]], task: Callable[[int], TrialTask]
) -> list[Path]:
    paths = []
    for r in results:
        folder.mkdir(parents=True, exist_ok=True)
        text, _ = trial_scenario_text(task(int(r["trial"])))
        path = folder / f"trial-{int(r['trial']):05d}.toml"
        path.write_text(text)
        paths.append(path)
    return paths


def _figures(
    outp: Path,
    summary: dict[str, Any],
    values: np.ndarray,
    ranked: list[dict[str, Any]],
    task: Callable[[int], TrialTask],
) -> list[str]:
    from vfix.campaign import figures as cf

    files = [cf.histogram(outp / "histogram.png", values, summary)]
    if ranked:
        k = int(ranked[0]["trial"])
        rerun = run_trial(task(k), out_dir=outp / "worst" / f"trial-{k:05d}", keep=True)
        summary["worst_rerun"] = {
            "trial": k,
            "value": rerun.get("value"),
            "status": rerun["status"],
            "reason": rerun.get("reason", ""),
            "reproduced": rerun.get("value") == ranked[0]["value"],
        }
        if rerun.get("_log") is not None:
            files.append(
                cf.worst_timeseries(
                    outp / "worst_timeseries.png", rerun["_built"], rerun["_log"], summary
                )
            )
    return [str(Path(f).relative_to(outp)) for f in files]

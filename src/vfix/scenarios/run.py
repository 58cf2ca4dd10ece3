"""Run one scenario: load, build, simulate, judge and write it, with outputs that never lie.

Phases: load the file → stage the output directory (:class:`vfix.scenarios.outputs.OutputDir`,
refused before any simulation if unwritable) → build → simulate → judge
(:func:`vfix.report.health.assess_built_run`) → write ``log.npz``, ``metrics.json``, figures
into the staging directory → rename it into place. ``vfix run`` is this function plus the
process's exit code (:mod:`vfix.cli.run`).

Every outcome is recorded in ``metrics.json`` (and in ``log.npz``'s ``meta_json``) as
``"status"``:

* ``"ok"``: the run completed and passed every health check;
* ``"failed"``: it completed but diverged or faulted (``"reason"`` and ``"failures"`` say which
  check, value and limit); :func:`run_scenario` returns the metrics;
* ``"aborted"``: an error or an interrupt (Ctrl-C, SIGTERM) stopped it; the samples done so far
  are saved with ``"reason"`` and ``"aborted_phase"``, then the exception is re-raised.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

from vfix.errors import ConfigurationError, OutputError, VfixError
from vfix.scenarios.outputs import OutputDir

__all__ = ["Terminated", "run_scenario"]

logger = logging.getLogger(__name__)


class Terminated(BaseException):
    """Raised in the main thread by :func:`vfix.cli.run.sigterm_raises` when SIGTERM arrives
    (like ``KeyboardInterrupt`` for Ctrl-C: not an ``Exception``, so nothing swallows it); a
    run interrupted by it saves its partial outputs."""


def _interrupt_reason(exc: BaseException) -> str:
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted (Ctrl-C / SIGINT)"
    if isinstance(exc, Terminated):
        return "terminated (SIGTERM)"
    text = str(exc)
    if len(text) > 300:
        text = text[:240] + " ... " + text[-50:]
    return f"{type(exc).__name__}: {text}"


def _minimal_metrics(built: Any, log: Any) -> dict[str, Any]:
    sc = built.scenario
    return {
        "scenario": str(sc.name),
        "title": str(sc.title)[:200],
        "kind": str(sc.kind),
        "seed": int(built.seed),
        "dt": float(log.dt) if log is not None and len(log) else None,
        "samples": len(log) if log is not None else 0,
    }


def _summary(built: Any, log: Any, aborted: bool) -> dict[str, Any]:
    """summarize(); for an aborted or failed run falls back to the basic keys if it fails."""
    from vfix.report.summary import summarize

    if len(log) == 0:
        return _minimal_metrics(built, log)
    if not aborted:
        return summarize(built, log)
    try:
        return summarize(built, log)
    except Exception as exc:  # the summary of a partial / diverged log is best effort
        logger.warning("summary of the aborted run failed (%s): basic metrics only", exc)
        return _minimal_metrics(built, log)


def run_scenario(
    scenario: str,
    out: str | Path | None = None,
    *,
    seed: int | None = None,
    duration: float | None = None,
    figures: bool = True,
    progress: bool = True,
    force: bool = False,
    robot: str | None = None,
) -> dict:
    """Load, build, simulate, judge and write one scenario (module docstring).

    Args:
        scenario: built-in name or path of a ``.toml`` file.
        out: output directory (default ``out/<name>``); staged and renamed into place.
        seed: overrides the file's seed (integer >= 0).
        duration: overrides the file's duration [s].
        figures: also write the figures (not for aborted runs).
        progress: show a progress bar on stderr.
        force: replace a previous run in ``out``.
        robot: a built-in arm name (``vfix run --robot``; :data:`vfix.robot.BUILTIN_ARMS`)
            that replaces the file's arm (:func:`vfix.scenarios.robots.select_robot`); None:
            the file's ``[robot]``.

    Returns:
        The metrics dict (``"status"`` ``"ok"`` or ``"failed"``).

    Raises:
        VfixError: refused before simulating (nothing written), or the run aborted (partial
            outputs written with ``"status": "aborted"``; the exception has ``.log``).
        KeyboardInterrupt, Terminated: interrupted (partial outputs written as above).
    """
    from vfix.scenarios import load_scenario

    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ConfigurationError(
            f"--seed must be an integer >= 0, got {seed!r}", name="--seed", value=seed
        )
    sc = load_scenario(scenario)
    if robot is not None:
        from vfix.scenarios.robots import check_robot_name

        check_robot_name(robot, file=str(sc.file))
    target = OutputDir(out if out is not None else Path("out") / sc.name, force=force)
    target.prepare()
    try:
        return _run_staged(sc, target, seed, duration, figures, progress, robot)
    finally:
        target.discard()  # no-op after a commit


def _run_staged(
    sc: Any,
    target: OutputDir,
    seed: int | None,
    duration: float | None,
    figures: bool,
    progress: bool,
    robot: str | None = None,
) -> dict:
    from vfix.scenarios.compile_ahead import CompileAhead

    # a cold cache: children compile the law's kernels while this process builds the run
    ahead = CompileAhead.start(sc, seed, robot)
    try:
        return _run_built(sc, target, seed, duration, figures, progress, robot, ahead)
    finally:
        if ahead is not None:
            ahead.cancel()  # no-op once waited for


def _run_built(
    sc: Any,
    target: OutputDir,
    seed: int | None,
    duration: float | None,
    figures: bool,
    progress: bool,
    robot: str | None,
    ahead: Any,
) -> dict:
    from vfix._progress import ProgressBar
    from vfix.scenarios import compile_ahead
    from vfix.scenarios.fit import fit_cache
    from vfix.scenarios.plausibility import check_resources

    # manifolds of type "fit" are fitted once and cached next to the output (OUT/../fits)
    with fit_cache(target.final.parent / "fits"):
        built = sc.build(seed=seed) if robot is None else sc.build(seed=seed, robot=robot)
    if duration is not None:
        built.duration = check_resources(
            duration,
            float(built.plant.dt),
            int(built.plant.config.substeps),
            file=None,
            key="--duration",
        )
    if ahead is not None:  # the loop's other kernels meanwhile, then the law's from the cache
        ahead.start_rest()
        compile_ahead.dry_run(sc, seed, robot)
        ahead.wait(quiet=not progress)
    bar = ProgressBar(built.duration, label=sc.name) if progress else None
    wall = time.perf_counter()
    try:
        log = built.simulate(progress=(lambda f: bar(f * built.duration)) if bar else None)
    except BaseException as exc:
        if bar:
            bar.close()
        partial = getattr(exc, "log", None)
        if partial is None:
            raise
        _write_aborted(built, partial, target, exc, "simulate", time.perf_counter() - wall)
        raise
    wall = time.perf_counter() - wall
    if bar:
        bar.close()
    phase = "summarize"
    try:
        metrics = _judge(built, log, wall)
        phase = "write"
        _write(built, log, metrics, target, figures)
    except OSError as exc:
        raise OutputError(
            f"writing the outputs for {str(target.final)!r} failed: {exc.strerror or exc}; "
            "nothing was written there (free space or choose another --out)"
        ) from exc
    except BaseException as exc:
        if isinstance(exc, VfixError | KeyboardInterrupt | Terminated):
            _write_aborted(built, log, target, exc, phase, wall)
        raise
    return metrics


def _judge(built: Any, log: Any, wall: float) -> dict[str, Any]:
    from vfix.report.health import assess_built_run

    failures = assess_built_run(built, log)
    metrics = _summary(built, log, aborted=bool(failures))
    sup = getattr(built, "supervisor", None)
    metrics["supervisor"] = {
        "enabled": sup is not None,
        "events": list(getattr(sup, "events", []) or []),
    }
    log.meta["supervisor_events"] = metrics["supervisor"]["events"]
    metrics["wall_time_s"] = wall
    metrics["real_time_factor"] = built.duration / wall if wall > 0 else float("inf")
    metrics["status"] = "failed" if failures else "ok"
    metrics["reason"] = "; ".join(f"{f.check}: {f.message}" for f in failures)
    metrics["failures"] = [f.as_dict() for f in failures]
    log.meta["status"] = metrics["status"]
    log.meta["reason"] = metrics["reason"]
    return metrics


def _write(built: Any, log: Any, metrics: dict[str, Any], target: OutputDir, figures: bool) -> None:
    from vfix.report.summary import write_outputs

    stage = target.staging
    assert stage is not None
    ok = metrics.get("status") == "ok"
    if figures and not ok:
        # figures of a diverged run are still useful, but must not stop the outputs
        write_outputs(built, log, metrics, stage, figures=False)
        try:
            from vfix.report.figures import write_figures
            from vfix.report.metrics import write_metrics_json

            files = write_figures(built, log, stage)
            metrics["figures"] = [str(Path(f).relative_to(stage)) for f in files]
            write_metrics_json(stage / "metrics.json", metrics)
        except (VfixError, ValueError, ArithmeticError, OverflowError) as exc:
            logger.warning("figures of the failed run not written: %s", exc)
            _remove_figures(stage)
    else:
        write_outputs(built, log, metrics, stage, figures=figures)
    target.commit()


def _remove_figures(stage: Path) -> None:
    for f in stage.iterdir():
        if f.suffix in (".png", ".pdf"):
            f.unlink(missing_ok=True)


def _write_aborted(
    built: Any, log: Any, target: OutputDir, exc: BaseException, phase: str, wall: float
) -> None:
    """Save the samples done so far with ``"status": "aborted"`` (no figures), commit."""
    from vfix.report.metrics import write_metrics_json

    stage = target.staging
    if stage is None:
        return
    reason = _interrupt_reason(exc)
    try:
        log.meta["status"] = "aborted"
        log.meta["reason"] = reason
        _remove_figures(stage)
        metrics = _summary(built, log, aborted=True) if phase == "simulate" else None
        if metrics is None:
            metrics = _minimal_metrics(built, log)
        metrics.update(
            status="aborted",
            reason=reason,
            aborted_phase=phase,
            failures=[{"check": "aborted", "message": reason, "time": None}],
            wall_time_s=wall,
        )
        metrics.pop("figures", None)
        log.save(stage / "log.npz")
        write_metrics_json(stage / "metrics.json", metrics)
        target.commit()
        logger.warning("run aborted (%s): partial outputs in %s", reason, target.final)
    except (OSError, VfixError) as write_exc:  # the original exception is what matters
        logger.error("could not save the partial outputs of the aborted run: %s", write_exc)
    except (KeyboardInterrupt, Terminated):
        logger.error("interrupted again while saving the partial outputs: nothing written")

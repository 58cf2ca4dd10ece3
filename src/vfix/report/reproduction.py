"""The reproduction report: the paper's five experiments simulated, ours next to the paper's.

:func:`write_report` reloads (``reuse``) or, through the ``run`` it is given, runs the
built-in scenarios ``paper-sec4``, ``paper-ex1`` … ``paper-ex4`` (SPEC §7) into
``runs_dir/<name>``, copies their PNG figures to ``<report dir>/figures/<name>/``
and writes a self-contained markdown report (``docs/reproduction.md`` by default): what is
simulated and which plant effects were on, then per experiment a table with the paper's figure
of merit, ours, our target and whether it is met, further measurements, and the figures.
Targets that are not met are stated with the measurement; a run that fails is reported as such.

This module only reads run directories (it imports neither the scenarios nor the simulator):
:func:`vfix.scenarios.reproduce.write_report` (what ``vfix report`` calls) gives it the
scenario runner and the scenario files' ``[plant]`` tables and descriptions.
"""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vfix.errors import ConfigurationError, VfixError
from vfix.report.targets import EXPERIMENTS

__all__ = [
    "PAPER_SCENARIOS",
    "DescribeScenario",
    "ExperimentResult",
    "RunScenario",
    "collect_experiment",
    "format_target",
    "format_value",
    "render_report",
    "table_row",
    "write_report",
]

logger = logging.getLogger(__name__)

PAPER_SCENARIOS: dict[str, str] = {
    "paper-sec4": "sec4",
    "paper-ex1": "ex1",
    "paper-ex2": "ex2",
    "paper-ex3": "ex3",
    "paper-ex4": "ex4",
}
"""Built-in scenario name -> experiment key (in report order)."""

PAPER_FIGURES: dict[str, str] = {
    "sec4": "Figs. 6, 7",
    "ex1": "Figs. 8, 9",
    "ex2": "Figs. 10, 11",
    "ex3": "Figs. 12, 13",
    "ex4": "Figs. 14, 15",
}

_OTHER_METRICS: tuple[tuple[str, str, float, str], ...] = (
    ("duration", "simulated duration", 1.0, "s"),
    ("samples", "samples", 1.0, ""),
    ("deviation_max", "max distance from the nominal manifold (plant)", 1e3, "mm"),
    ("deviation_rms", "RMS distance from the nominal manifold (plant)", 1e3, "mm"),
    ("xi_tracking_error_max", "max |ξ − ξ^p| (plant ξ vs reference)", 1e3, "mm"),
    ("xi_tracking_error_rms", "RMS |ξ − ξ^p|", 1e3, "mm"),
    ("penetration_max", "max penetration depth into the forbidden region as a set (plant)", 1e3,
     "mm"),
    ("penetration_face_max", "max penetration of the deepest single face (plant)", 1e3, "mm"),
    ("time_in_forbidden", "time inside the forbidden region", 1.0, "s"),
    ("region_unbounded_time", "time outside every patch's domain (not measured)", 1.0, "s"),
    ("eta_error_max", "max ‖η − η^p‖ (telemetry)", 1e3, "mm"),
    ("eta_error_rms", "RMS ‖η − η^p‖ (telemetry)", 1e3, "mm"),
    ("orientation_deviation_max", "max orientation deviation from σ_r (plant)", 180 / math.pi,
     "deg"),
    ("peak_operator_force", "peak operator force (true)", 1.0, "N"),
    ("rms_operator_force", "RMS operator force (true)", 1.0, "N"),
    ("peak_operator_torque", "peak operator torque (true)", 1.0, "Nm"),
    ("peak_command", "peak command |u_i|", 1.0, "Nm or rad/s"),
    ("peak_tau", "peak joint torque", 1.0, "Nm"),
    ("peak_tcp_speed", "peak TCP speed", 1.0, "m/s"),
    ("peak_tcp_acceleration", "peak TCP acceleration (Δv_tcp / T_s, no filter)", 1.0, "m/s²"),
    ("torque_limit_samples", "samples with a joint torque at its limit", 1.0, ""),
    ("mode_switches", "controller mode switches", 1.0, ""),
    ("real_time_factor", "simulated s per wall s", 1.0, ""),
)  # fmt: skip


@dataclass
class ExperimentResult:
    """What the report knows about one paper experiment.

    Attributes:
        name: scenario name (``paper-ex2``).
        experiment: experiment key (``ex2``).
        run_dir: where its run lives.
        metrics: the loaded ``metrics.json`` (None if the run failed).
        error: the failure message, if any.
        reused: the metrics were reused, not recomputed.
        plant_table: the scenario file's ``[plant]`` table (None if the file is unavailable).
        description: the scenario's description.
        figures: copied PNGs, paths relative to the report's directory.
    """

    name: str
    experiment: str
    run_dir: Path
    metrics: dict[str, Any] | None = None
    error: str | None = None
    reused: bool = False
    plant_table: dict[str, Any] | None = None
    description: str = ""
    figures: list[str] = field(default_factory=list)


# ============================================================================ formatting
def format_value(value: Any, scale: float = 1.0) -> str:
    """A number for the report: ``value·scale`` with 4 significant digits; None/NaN -> n/a."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int) and scale == 1.0:
        return str(value)
    if isinstance(value, int | float):
        v = float(value) * scale
        return f"{v:.4g}" if math.isfinite(v) else "n/a"
    return str(value)


def format_target(entry: dict[str, Any]) -> str:
    """The target of a ``metrics["targets"]`` entry, e.g. ``≤ 0.1 mm`` or ``0.9–1.1``."""
    scale = float(entry.get("scale", 1.0))
    unit = entry.get("unit", "")
    rel = entry.get("relation", "<=")
    tgt = entry.get("target")
    if rel == "in" and isinstance(tgt, list | tuple) and len(tgt) == 2:
        text = f"{format_value(tgt[0], scale)}–{format_value(tgt[1], scale)}"
    else:
        text = f"{'≤' if rel == '<=' else '≥'} {format_value(tgt, scale)}"
    return f"{text} {unit}".strip()


def _paper(entry: dict[str, Any]) -> str:
    if entry.get("paper_text"):
        return str(entry["paper_text"])
    if entry.get("paper") is not None:
        scale = float(entry.get("scale", 1.0))
        return f"{format_value(entry['paper'], scale)} {entry.get('unit', '')}".strip()
    return "—"


def _ours(entry: dict[str, Any]) -> str:
    if entry.get("ours") is None:
        return "not measured"
    value = format_value(entry.get("ours"), float(entry.get("scale", 1.0)))
    return f"{value} {entry.get('unit', '')}".strip()


def _met(entry: dict[str, Any]) -> str:
    return "met" if entry.get("met") else "**NOT MET**"


def table_row(*cells: Any) -> str:
    """A markdown table row; ``|`` inside a cell is escaped (``\\|``)."""
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"


def _target_row(entry: dict[str, Any]) -> str:
    return table_row(
        entry.get("label", ""), _paper(entry), _ours(entry), format_target(entry), _met(entry)
    )


# ============================================================================ collecting
def _load_metrics(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ConfigurationError(
            f"{path} is not valid JSON: {exc}", name="metrics.json", value=str(path)
        ) from exc


RunScenario = Callable[[str, Path, int | None], Any]
"""``run(name, run_dir, seed)``: runs scenario ``name`` into ``run_dir`` (writes its
``metrics.json`` and figures), raises a :class:`~vfix.errors.VfixError` if the run fails."""

DescribeScenario = Callable[[str], tuple[dict[str, Any] | None, str]]
"""``describe(name) -> (plant table or None, description)`` of a scenario file."""


def collect_experiment(
    name: str,
    run_dir: str | Path,
    *,
    reuse: bool = False,
    seed: int | None = None,
    run: RunScenario | None = None,
    describe: DescribeScenario | None = None,
) -> ExperimentResult:
    """Run one paper scenario into ``run_dir`` through ``run`` (or reuse its ``metrics.json``)
    and load it.

    A :class:`~vfix.errors.VfixError` during the run is recorded in ``error`` (the report
    states it) instead of aborting the whole report.

    Raises:
        ConfigurationError: the run is needed (no ``reuse`` or no ``metrics.json``) but no
            ``run`` was given.
    """
    run_dir = Path(run_dir)
    exp = PAPER_SCENARIOS.get(name, name)
    plant_table, description = describe(name) if describe is not None else (None, "")
    res = ExperimentResult(name, exp, run_dir, plant_table=plant_table, description=description)
    mfile = run_dir / "metrics.json"
    if reuse and mfile.is_file():
        res.metrics = _load_metrics(mfile)
        res.reused = True
        return res
    if run is None:
        raise ConfigurationError(
            f"{str(mfile)!r} must be computed but no scenario runner was given: use "
            "vfix.scenarios.write_report (or `vfix report`) to run the scenarios",
            name="run",
            value=run,
        )
    logger.info("running %s into %s", name, run_dir)
    try:
        run(name, run_dir, seed)
    except VfixError as exc:
        logger.warning("%s failed: %s", name, exc)
        res.error = f"{type(exc).__name__}: {exc}"
        return res
    res.metrics = _load_metrics(mfile)
    return res


def _copy_figures(res: ExperimentResult, report_dir: Path) -> None:
    if res.metrics is None:
        return
    listed = [f for f in res.metrics.get("figures", []) if str(f).endswith(".png")]
    files = [res.run_dir / f for f in listed] if listed else sorted(res.run_dir.glob("*.png"))
    dest_dir = report_dir / "figures" / res.name
    for src in files:
        if not src.is_file():
            logger.warning("figure %s listed in metrics.json is missing", src)
            continue
        dest_dir.mkdir(parents=True, exist_ok=True)
        dest = dest_dir / src.name
        if src.resolve() != dest.resolve():
            shutil.copyfile(src, dest)
        res.figures.append(Path(os.path.relpath(dest, report_dir)).as_posix())


# ============================================================================ rendering
def _plant_row(res: ExperimentResult) -> str:
    pl = (res.metrics or {}).get("plant") or {}
    sensor = pl.get("sensor") or {}

    def val(key: str, unit: str = "") -> str:
        v = pl.get(key)
        return "n/a" if v is None else f"{format_value(v)} {unit}".strip()

    friction = "n/a"
    if "friction" in pl:
        friction = "on" if pl["friction"] else "off"
        if pl["friction"] and pl.get("viscous") is not None and pl.get("coulomb") is not None:
            vmax = max(float(x) for x in pl["viscous"])
            cmax = max(float(x) for x in pl["coulomb"])
            friction += f" (viscous ≤ {vmax:.3g} Nms/rad, Coulomb ≤ {cmax:.3g} Nm)"
    noise = "n/a"
    if sensor:
        noise = (
            f"{format_value(sensor.get('noise_std_force'))} N / "
            f"{format_value(sensor.get('noise_std_torque'))} Nm"
        )
    bias = sensor.get("bias")
    bias_text = "n/a" if bias is None else ("0" if not any(bias) else format_value(
        max(abs(float(x)) for x in bias)) + " (max |b_i|)")  # fmt: skip
    cutoff = sensor.get("cutoff_hz")
    filt = (
        "none" if sensor and cutoff is None else (f"{format_value(cutoff)} Hz" if cutoff else "n/a")
    )
    servo = val("servo_bandwidth_hz", "Hz")
    if pl.get("command_mode") == "torque":
        servo = "— (torque mode)"
    explicit = ", ".join(
        f"{k}"
        for k in sorted(res.plant_table or {})
        if not isinstance((res.plant_table or {})[k], dict)
    )
    if res.plant_table and "sensor" in res.plant_table:
        explicit = ", ".join(x for x in (explicit, "sensor.*") if x)
    return table_row(
        res.name, val("dt", "s"), val("substeps"), val("integrator"), val("command_mode"),
        friction, noise, bias_text, filt, servo, explicit or "—",
    )  # fmt: skip


def _headline_rows(headline: dict[str, Any]) -> list[str]:
    rows = []
    for key, value in headline.items():
        if key in ("segments", "state_sequence"):
            continue
        if isinstance(value, dict):
            for sub, v in value.items():
                if not isinstance(v, dict | list):
                    rows.append(table_row(f"{key}.{sub}", format_value(v)))
        elif not isinstance(value, list):
            rows.append(table_row(key, format_value(value)))
    return rows


def _experiment_section(res: ExperimentResult) -> list[str]:
    exp = res.experiment
    out = [f"## {res.name}: {EXPERIMENTS.get(exp, exp)}", ""]
    if res.description:
        out += [res.description, ""]
    if res.error is not None:
        out += [f"**Run failed**: `{res.error}`. No measurements for this experiment.", ""]
        return out
    m = res.metrics or {}
    out.append(
        f"Run directory `{res.run_dir.as_posix()}`"
        + (" (reused)" if res.reused else "")
        + f"; seed {m.get('seed', 'n/a')}; scenario title: {m.get('title', res.name)}."
    )
    out.append("")
    targets = m.get("targets") or {}
    if targets:
        out += [
            "| figure of merit | paper | ours | target | met? |",
            "|---|---|---|---|---|",
        ]
        out += [_target_row(e) for e in targets.values()]
        out.append("")
        for e in targets.values():
            if not e.get("met"):
                why = f" Why: {e['note']}." if e.get("note") else ""
                out.append(
                    f"**Target not met** — {e.get('label', '')}: measured {_ours(e)}, "
                    f"target {format_target(e)} (paper: {_paper(e)}).{why}"
                )
                out.append("")
    else:
        out += ["No targets in metrics.json (the scenario sets no `experiment` key?).", ""]
    headline = m.get("headline") or {}
    if headline.get("distance_max") is not None:
        nominal = headline.get("distance_nominal_max")
        extra = (
            f"; from the circle at rest {format_value(nominal, 1e3)} mm (it moves by Δσ(t))"
            if nominal is not None
            else ""
        )
        out += [
            "**Headline (plant truth):** max distance of the TCP from the manifold itself "
            f"(closest point over the bounded manifold, ends and edges included) "
            f"{format_value(headline.get('distance_max'), 1e3)} mm, next to max |ξ| "
            f"{format_value(headline.get('xi_max'), 1e3)} mm{extra}.",
            "",
        ]
    rows = _headline_rows(headline)
    if rows:
        out += ["Experiment measurements (SI units unless stated):", ""]
        out += ["| quantity | value |", "|---|---|", *rows, ""]
    segs = headline.get("segments") or []
    if segs:
        out += [
            "Path segments (from the scenario's `analysis.segments`):",
            "",
            "| segment | t0 [s] | t1 [s] | dominant state | max penetration, set [mm] "
            "| deepest face [mm] |",
            "|---|---|---|---|---|---|",
        ]
        for s in segs:
            pen = format_value(s.get("penetration_max"), 1e3)
            out.append(
                table_row(
                    s.get("label"),
                    format_value(s.get("t0")),
                    format_value(s.get("t1")),
                    s.get("dominant_state", "n/a"),
                    pen,
                    format_value(s.get("penetration_face_max"), 1e3),
                )
            )
        out.append("")
    seq = headline.get("state_sequence") or []
    if seq:
        text = " → ".join(str(x) for x in seq[:40]) + (" → …" if len(seq) > 40 else "")
        out += [f"State sequence: {text}", ""]
    other = [
        table_row(label, f"{format_value(m[key], scale)} {unit}".strip())
        for key, label, scale, unit in _OTHER_METRICS
        if key in m and not isinstance(m[key], dict | list)
    ]
    if other:
        out += ["Generic measurements:", "", "| quantity | value |", "|---|---|", *other, ""]
    for fig in res.figures:
        stem = Path(fig).stem
        out += [f"![{res.name} {stem}]({fig})", ""]
    return out


def render_report(results: list[ExperimentResult]) -> str:
    """The markdown text of the report for collected experiments (figures already copied)."""
    lines = [
        "# Reproduction of the paper's experiments in simulation",
        "",
        "Generated by `vfix report` (`vfix.scenarios.reproduce.write_report`). Do not edit by "
        "hand; rerun `vfix report` (add `--reuse` to reuse existing runs).",
        "",
        "## What is simulated",
        "",
        "Each of the paper's five experiments (Sec. IV-B and Examples 1–4 of Sec. V) is a "
        "built-in scenario (`vfix/scenarios/builtin/paper-*.toml`), simulated at the control "
        "period of its `[plant]` table against a MuJoCo model of the built-in six-axis robot. "
        "The controller sees only what a real one would: sampled joint positions and velocities "
        "and the force/torque sensor reading (one sample of latency). The operator is simulated "
        "(a hand modelled as a spring-damper pulling the tool towards a moving target, plus "
        "scripted pushes). Every figure of merit is computed from PLANT truth — the logged TCP "
        "pose and the operator wrench actually applied — not from the controller's estimates. "
        "The paper's numbers come from a real robot; in simulation we aim to beat them.",
        "",
        "Plant effects that were on (effective values of each run; the last column lists the "
        "keys set explicitly in the scenario's `[plant]` table, the rest are PlantConfig "
        "defaults):",
        "",
        "| scenario | control period | substeps | integrator | command | joint friction | "
        "F/T noise std (force / torque) | F/T bias | F/T low-pass | velocity-servo bandwidth | "
        "set in [plant] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [_plant_row(r) for r in results if r.metrics is not None]
    lines += [
        "",
        "## Summary",
        "",
        "| experiment | paper | figure of merit | paper's value | ours | target | met? |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in results:
        if r.metrics is None:
            lines.append(
                f"| {r.name} | {PAPER_FIGURES.get(r.experiment, '')} | run failed | — | — | — | "
                "**NOT MET** |"
            )
            continue
        for e in (r.metrics.get("targets") or {}).values():
            lines.append(
                table_row(
                    r.name,
                    PAPER_FIGURES.get(r.experiment, ""),
                    e.get("label", ""),
                    _paper(e),
                    _ours(e),
                    format_target(e),
                    _met(e),
                )
            )
    n_all = sum(len((r.metrics or {}).get("targets") or {}) for r in results)
    n_met = sum(
        1
        for r in results
        for e in ((r.metrics or {}).get("targets") or {}).values()
        if e.get("met")
    )
    failed = [r.name for r in results if r.error is not None]
    lines += ["", f"{n_met} of {n_all} targets met."]
    if failed:
        lines.append(f"Runs that failed: {', '.join(failed)}.")
    lines.append("")
    for r in results:
        lines += _experiment_section(r)
    return "\n".join(lines).rstrip() + "\n"


def write_report(
    runs_dir: str | Path,
    output_md: str | Path,
    reuse: bool = False,
    seed: int | None = None,
    *,
    run: RunScenario | None = None,
    describe: DescribeScenario | None = None,
) -> Path:
    """Run (through ``run``) or reuse the five paper scenarios and write the reproduction report.

    Args:
        runs_dir: root of the run directories; scenario ``<name>`` runs into ``runs_dir/<name>``.
        output_md: the markdown file to write (e.g. ``docs/reproduction.md``); figures are copied
            to ``<its directory>/figures/<name>/`` and embedded with relative paths.
        reuse: reuse ``runs_dir/<name>/metrics.json`` (and its PNGs) where it exists instead of
            running again.
        seed: random seed for the runs (None: each scenario file's seed).
        run: the scenario runner (:data:`RunScenario`); needed unless every run is reused.
        describe: the scenario files' plant tables and descriptions (:data:`DescribeScenario`;
            None: the report shows the plant as recorded in each ``metrics.json``).

    Returns:
        The path of the written report.

    Raises:
        ConfigurationError: a run is needed and ``run`` is None.
    """
    runs = Path(runs_dir)
    output = Path(output_md)
    output.parent.mkdir(parents=True, exist_ok=True)
    results = []
    for name in PAPER_SCENARIOS:
        res = collect_experiment(
            name, runs / name, reuse=reuse, seed=seed, run=run, describe=describe
        )
        _copy_figures(res, output.parent)
        results.append(res)
    output.write_text(render_report(results))
    logger.info("wrote %s", output)
    return output

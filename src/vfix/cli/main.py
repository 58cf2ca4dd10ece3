"""The ``vfix`` command line: run scenarios, list them, write the reproduction report, compare.

Examples::

    vfix scenarios                       # list the built-in scenarios
    vfix warmup                          # compile (and cache) the numba kernels once
    vfix run paper-ex4 --out out/ex4     # simulate, write log.npz, metrics.json and figures
    vfix run my_fixture.toml --seed 3    # a scenario file of your own
    vfix report                          # regenerate docs/reproduction.md from the paper runs
    vfix compare paper-ex2               # PFC/SFC fixture against the baselines
    vfix campaign paper-ex4 --campaign c.toml --trials 200 --workers 2 --out out/c
    vfix play paper-ex1                  # browser playground: drag the hand (vfix[play])
    vfix fit scan.csv --out patch.toml   # fit a surface to data, write its manifold table
    vfix reach paper-ex4 --robot vfix6   # can the arm reach the scenario? margins, in seconds
    vfix drive paper-ex4 --robot sim     # the fixture in real time (sim, ur:ADDR, franka:ADDR)
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from vfix.cli import drive as _drive_cli
from vfix.cli import fit as _fit_cli
from vfix.cli import play as _play_cli
from vfix.cli import reach as _reach_cli
from vfix.cli.run import run_scenario
from vfix.errors import ScenarioError, VfixError

__all__ = ["main", "run_scenario"]

logger = logging.getLogger(__name__)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="vfix",
        description="Virtual fixtures by path/surface following control (Bischof et al.).",
    )
    p.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser(
        "run",
        help="simulate a scenario",
        description=(
            "Simulate a scenario (a built-in name, see `vfix scenarios`, or a TOML file; format in "
            "docs/scenarios.md) against the MuJoCo plant and write OUT/log.npz "
            "(docs/log-format.md), OUT/metrics.json and, for scenarios with a figure set, "
            "OUT/*.png and OUT/*.pdf. Prints a summary table."
        ),
    )
    r.add_argument("scenario", help="built-in scenario name or path to a .toml file")
    # a str, not a Path: Path('') would silently become the current directory
    r.add_argument("--out", default=None, help="output directory (default out/<name>)")
    r.add_argument("--seed", type=int, default=None, help="random seed (default: the file's)")
    r.add_argument(
        "--robot",
        default=None,
        metavar="NAME",
        help="run on this built-in arm instead of the file's (vfix6, vfix7; docs/robot.md)",
    )
    r.add_argument(
        "--duration", type=float, default=None, help="override the simulated duration [s]"
    )
    r.add_argument("--no-figures", action="store_true", help="skip the figures")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument(
        "--force", action="store_true", help="replace a previous run in --out (atomically)"
    )

    sub.add_parser("scenarios", help="list the built-in scenarios")

    w = sub.add_parser(
        "warmup",
        help="compile the numba kernels once (what a fresh install's first run would do)",
        description=(
            "Run the built-in scenarios that engage every law family (kinematic and dynamic "
            "PFC/SFC, admittance, forbidden region) without outputs, so that their compiled "
            "kernels are cached and later runs start at once. Prints which scenario it runs and "
            "the compile progress; takes a few seconds when everything is cached."
        ),
    )
    w.add_argument(
        "scenarios", nargs="*", help=f"scenarios to run (default: {' '.join(WARMUP_SCENARIOS)})"
    )

    rep = sub.add_parser(
        "report",
        help="write docs/reproduction.md from the paper experiments",
        description=(
            "Run (or reuse, with --reuse) the five paper scenarios and write the reproduction "
            "report: the paper's figures of merit next to ours, with the figures embedded."
        ),
    )
    rep.add_argument("--runs", type=Path, default=Path("out"), help="run directory root")
    rep.add_argument("--output", type=Path, default=Path("docs/reproduction.md"))
    rep.add_argument("--reuse", action="store_true", help="reuse existing runs in --runs")
    rep.add_argument("--seed", type=int, default=None)

    c = sub.add_parser(
        "compare",
        help="compare the PFC/SFC fixture with the baseline methods on one scenario",
    )
    c.add_argument("scenario")
    c.add_argument("--out", type=Path, default=None)
    c.add_argument("--seed", type=int, default=None)

    cp = sub.add_parser(
        "campaign",
        help="many randomized trials (or a parameter sweep) of one scenario",
        description=(
            "Run N randomized trials of a scenario (randomization declared in its [campaign] "
            "table or in --campaign FILE; docs/campaigns.md) on a local process pool or on Ray. "
            "Writes DIR/trials.csv, DIR/summary.json, figures and the worst trials as scenario "
            "files; rerunning the same command resumes."
        ),
    )
    cp.add_argument("scenario", help="built-in scenario name or path to a .toml file")
    cp.add_argument("--campaign", type=Path, default=None, help="a separate campaign file")
    cp.add_argument("--trials", type=int, default=None, help="number of trials N")
    cp.add_argument("--workers", type=int, default=1, help="parallel trials (default 1)")
    cp.add_argument("--out", type=Path, default=None, help="output directory")
    cp.add_argument("--backend", choices=("local", "ray"), default="local")
    cp.add_argument("--address", default=None, help="Ray cluster address (default: local Ray)")
    cp.add_argument("--seed", type=int, default=None, help="campaign seed")
    cp.add_argument("--duration", type=float, default=None, help="simulated time per trial [s]")
    cp.add_argument("--metric", default=None, help="headline figure (a metrics.json key)")
    cp.add_argument("--worst", type=int, default=None, help="worst trials to write out")
    cp.add_argument("--format", choices=("csv", "parquet"), default="csv", dest="table_format")
    cp.add_argument("--no-figures", action="store_true", help="skip figures and the worst rerun")
    cp.add_argument(
        "--fail-on-violation",
        action="store_true",
        help="exit with status 1 if a trial failed or exceeded the bound",
    )
    cp.add_argument("--quiet", action="store_true", help="no progress output")
    cp.add_argument(
        "--trial",
        type=int,
        default=None,
        metavar="K",
        help="rerun trial K alone with vfix run's outputs in DIR/trial-K/ (no campaign)",
    )

    rep.add_argument(
        "--campaign",
        type=Path,
        action="append",
        default=[],
        dest="campaigns",
        help="also include this campaign directory's summary (repeatable)",
    )

    _play_cli.add_parser(sub)
    _fit_cli.add_parser(sub)
    _reach_cli.add_parser(sub)
    _drive_cli.add_parser(sub)
    return p


#: the built-in scenarios `vfix warmup` runs: together they engage the kinematic and dynamic
#: laws on paths and surfaces, the admittance law and the forbidden-region controller
WARMUP_SCENARIOS = (
    "table1-static-hard-path-kinematic",
    "table1-static-hard-path-dynamic",
    "table1-static-hard-surface-kinematic",
    "table1-static-hard-surface-dynamic",
    "paper-ex4",
)


def _cmd_warmup(args: argparse.Namespace) -> int:
    import tempfile
    import time

    from vfix.cli.run import run_scenario

    names = list(args.scenarios) or list(WARMUP_SCENARIOS)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="vfix-warmup-") as tmp:
        for i, name in enumerate(names):
            print(f"vfix warmup: [{i + 1}/{len(names)}] {name}", file=sys.stderr, flush=True)
            run_scenario(name, Path(tmp) / f"run{i}", figures=False, progress=False)
    print(
        f"vfix warmup: done in {time.perf_counter() - t0:.0f} s; kernels cached",
        file=sys.stderr,
    )
    return 0


def _cmd_scenarios() -> int:
    from vfix.scenarios import builtin_scenario_names, load_scenario

    names = builtin_scenario_names()
    width = max(len(n) for n in names)
    for n in names:
        sc = load_scenario(n)
        print(f"{n:<{width}}  {sc.title}")
    return 0


def _print_table(title: str, rows: list[tuple[str, str]]) -> None:
    width = max(len(k) for k, _ in rows) if rows else 0
    print(title)
    print("-" * max(len(title), width + 20))
    for k, v in rows:
        print(f"  {k:<{width}}  {v}")


def _fmt(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _cmd_run(args: argparse.Namespace) -> int:
    from vfix.cli.run import exit_code, run_scenario, sigterm_raises

    try:
        with sigterm_raises():
            metrics = run_scenario(
                args.scenario,
                args.out,
                seed=args.seed,
                duration=args.duration,
                figures=not args.no_figures,
                progress=not args.quiet,
                force=args.force,
                robot=args.robot,
            )
    except (KeyboardInterrupt, VfixError) as exc:
        _print_abort(exc, args.scenario)
        return exit_code(exc=exc)
    except BaseException as exc:
        from vfix.cli.run import Terminated

        if not isinstance(exc, Terminated):
            raise
        _print_abort(exc, args.scenario)
        return exit_code(exc=exc)
    rows = [(k, _fmt(v)) for k, v in metrics.items() if not isinstance(v, dict | list)]
    _print_table(f"vfix run {args.scenario}: summary", rows)
    if metrics.get("status") != "ok":
        print(
            _short(f"vfix: run of {args.scenario} FAILED: {metrics.get('reason', '')}"),
            file=sys.stderr,
        )
    return exit_code(metrics)


def _print_abort(exc: BaseException, scenario: str) -> None:
    if getattr(exc, "log", None) is not None:
        print(_short(f"vfix: run of {scenario} aborted: {_short(exc)}"), file=sys.stderr)
    elif isinstance(exc, ScenarioError) or not isinstance(exc, VfixError):
        print(f"vfix: error: {_short(exc)}", file=sys.stderr)
    else:  # name the scenario the error belongs to
        print(_short(f"vfix: error: {scenario}: {_short(exc)}"), file=sys.stderr)


def _short(exc: BaseException, limit: int = 400) -> str:
    """The message of ``exc``, at most ``limit`` characters (the middle elided)."""
    text = str(exc) or type(exc).__name__
    if len(text) <= limit:
        return text
    return text[: limit - 80] + " [...] " + text[-73:]


def _cmd_report(args: argparse.Namespace) -> int:
    from vfix.scenarios.reproduce import write_report

    path = write_report(args.runs, args.output, reuse=args.reuse, seed=args.seed)
    if args.campaigns:
        from vfix.campaign import campaign_markdown

        text = path.read_text().rstrip("\n") + "\n\n" + campaign_markdown(args.campaigns)
        path.write_text(text)
    print(f"wrote {path}")
    return 0


def _cmd_campaign(args: argparse.Namespace) -> int:
    from vfix.campaign import run_campaign
    from vfix.cli.progress import CampaignBar

    out = args.out if args.out is not None else Path("out") / f"campaign-{Path(args.scenario).stem}"
    if args.trial is not None:
        from vfix.campaign import rerun_trial

        r = rerun_trial(
            args.scenario, out, args.trial, seed=args.seed, campaign_file=args.campaign,
            duration=args.duration, metric=args.metric,
        )  # fmt: skip
        keys = ("trial", "seed", "status", "reason", "metric", "value", "bound", "reproduced")
        rows = [(k, _fmt(r.get(k))) for k in keys if k in r]
        rows.append(("output", str(Path(out) / f"trial-{args.trial:05d}")))
        _print_table(f"vfix campaign {args.scenario} --trial {args.trial}", rows)
        return 0
    bar = None if args.quiet else CampaignBar(label=Path(args.scenario).stem)
    summary = run_campaign(
        args.scenario,
        out,
        trials=args.trials,
        workers=args.workers,
        backend=args.backend,
        address=args.address,
        seed=args.seed,
        campaign_file=args.campaign,
        duration=args.duration,
        metric=args.metric,
        worst=args.worst,
        table_format=args.table_format,
        figures=not args.no_figures,
        progress=bar,
    )
    if bar is not None:
        bar.close()
    run = summary.get("run", {})
    rows = [
        ("trials", _fmt(summary["trials"])),
        ("status counts", _fmt(summary["status_counts"])),
        ("metric", _fmt(summary["metric"])),
        ("bound", _fmt(summary["bound"])),
        ("worst", f"{_fmt(summary['worst'])} (trial {summary['worst_trial']})"),
        ("p99", _fmt(summary["p99"])),
        ("failures", _fmt(summary["failures"])),
        ("violations", _fmt(summary["violations"])),
        ("trials run now", _fmt(run.get("trials_run"))),
        ("trials per minute", _fmt(run.get("trials_per_minute"))),
        ("output", str(out)),
    ]
    _print_table(f"vfix campaign {args.scenario}: summary", rows)
    if args.fail_on_violation and (summary["failures"] or summary["violations"]):
        return 1
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from vfix.scenarios.compare import compare

    table = compare(args.scenario, out=args.out, seed=args.seed)
    print(table)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``vfix`` command. Returns the process exit code."""
    args = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.WARNING - 10 * min(args.verbose, 2),
        format="%(levelname)s %(name)s: %(message)s",
    )
    # the first run of a fresh install compiles the numba kernels: say so (quiet when cached)
    from vfix._jit import compile_notice  # imports numba: not for `vfix --help`

    quiet = bool(getattr(args, "quiet", False))
    try:
        with compile_notice(enabled=not quiet, key=_compile_key(args)):
            return _dispatch(args)
    except VfixError as exc:
        print(f"vfix: error: {_short(exc)}", file=sys.stderr)
        return 2


def _compile_key(args: argparse.Namespace) -> str:
    """The command a first run's compile seconds are recorded for (``"run paper-ex4"``,
    ``"run paper-ex4 vfix7"``, ``"warmup"``): the notice's "~N s" next time."""
    parts = (args.command, getattr(args, "scenario", None), getattr(args, "robot", None))
    return " ".join(str(p) for p in parts if p)


def _dispatch(args: argparse.Namespace) -> int:
    """Run the sub-command of parsed ``args``; returns the exit code."""
    if args.command == "scenarios":
        return _cmd_scenarios()
    if args.command == "run":
        return _cmd_run(args)
    if args.command == "warmup":
        return _cmd_warmup(args)
    if args.command == "report":
        return _cmd_report(args)
    if args.command == "compare":
        return _cmd_compare(args)
    if args.command == "campaign":
        return _cmd_campaign(args)
    if args.command == "play":
        return _play_cli.run(args)
    if args.command == "fit":
        return _fit_cli.run(args)
    if args.command == "reach":
        return _reach_cli.run(args)
    if args.command == "drive":
        return _drive_cli.run(args)
    return 1  # pragma: no cover - argparse enforces a command


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""``vfix play``: the command-line entry of the browser playground (:mod:`vfix.play`)."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``play`` subcommand."""
    p = sub.add_parser(
        "play",
        help="browser playground: drag the hand, feel the fixture hold (live)",
        description=(
            "Serve a 3-D playground on viser: the scenario's robot and fixture, a hand you drag "
            "(the simulated operator's spring-damper pulls the tool towards it), pushes along "
            "the manifold frame, live plots of η, ξ, the operator force and the controller "
            "mode, paced to the wall clock. Record writes log.npz and metrics.json as `vfix "
            "run` does; --log replays one. Needs `pip install 'vfix[play]'`."
        ),
    )
    p.add_argument(
        "scenario", nargs="?", default=None, help="built-in name or .toml file (default paper-ex1)"
    )
    p.add_argument("--host", default="127.0.0.1", help="listen address (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8080, help="TCP port (default 8080; 0: any free)")
    p.add_argument("--log", type=Path, default=None, help="replay a recorded log.npz")
    p.add_argument("--out", type=Path, default=Path("out/play"), help="directory for recordings")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: the file's)")


def run(args: argparse.Namespace) -> int:
    """Run ``vfix play`` until Ctrl-C; returns the exit code."""
    from vfix.play.app import serve

    serve(args.scenario, host=args.host, port=args.port, log=args.log, out_dir=args.out,
          seed=args.seed)  # fmt: skip
    return 0

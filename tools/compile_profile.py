"""Summarise a first run's numba compilations (the ``VFIX_COMPILE_LOG`` file of vfix._jit).

Usage::

    VFIX_COMPILE_LOG=first-run.jsonl NUMBA_CACHE_DIR=$(mktemp -d) \\
        vfix run table1-static-hard-surface-dynamic --quiet
    python tools/compile_profile.py first-run.jsonl [--top 25]

Prints the entries (compilations started from Python, in order, with the seconds of all they
compiled), the functions with the most own seconds (typing, lowering and LLVM of the function
with its callees' code linked in) and the own seconds per module. Seconds are wall time.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path


def load(path: Path) -> list[dict]:
    """The records of a ``VFIX_COMPILE_LOG`` file (one JSON object per line)."""
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def summary(records: list[dict], top: int = 25) -> str:
    """The three tables described in the module docstring, as text."""
    total = sum(r["own_seconds"] for r in records)
    lines = [f"{len(records)} compilations, {total:.1f} s", "", "entries (from Python):"]
    for r in records:
        if r["depth"] == 0:
            n = sum(1 for x in records if x["entry"] == r["name"])
            lines.append(f"  {r['seconds']:7.1f} s  {n:3d} functions  {r['name']}")
    lines += ["", f"most own seconds (top {top}):"]
    own: dict[str, float] = defaultdict(float)
    for r in records:
        own[r["name"]] += r["own_seconds"]
    for name, s in sorted(own.items(), key=lambda kv: -kv[1])[:top]:
        lines.append(f"  {s:7.1f} s  {100 * s / total:4.1f} %  {name}")
    lines += ["", "own seconds per module:"]
    mod: dict[str, float] = defaultdict(float)
    for name, s in own.items():
        mod[name.rsplit(".", 1)[0] if not name.startswith("numba.") else "numba (library)"] += s
    for name, s in sorted(mod.items(), key=lambda kv: -kv[1]):
        lines.append(f"  {s:7.1f} s  {100 * s / total:4.1f} %  {name}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log", type=Path)
    ap.add_argument("--top", type=int, default=25)
    args = ap.parse_args()
    print(summary(load(args.log), args.top))


if __name__ == "__main__":
    main()

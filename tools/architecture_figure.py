"""Draw docs/figures/architecture.svg: the packages of vfix and the imports they may make.

Run: ``python tools/architecture_figure.py`` (writes the SVG; ``--out`` for another path).

The graph is read from the table "may import" of docs/architecture.md (the one
tests/test_architecture.py checks the code against), so the picture shows what the test
enforces. Packages are placed in rows by their longest chain of allowed imports down to
``geometry``; the arrows are the table's transitive reduction (a package may import what the
arrows lead to: the table is closed under that, which the test checks).
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"

PLACES = {
    "geometry": (0.0, 0),
    "robot": (0.0, 1),
    "control": (-1.6, 2),
    "sim": (2.6, 3),
    "fixtures": (-3.0, 3),
    "baselines": (-0.3, 3),
    "report": (-1.6, 4),
    "scenarios": (0.6, 5),
    "campaign": (-1.8, 6),
    "play": (1.0, 6),
    "drivers": (3.6, 6),
    "cli": (0.6, 7),
}
"""Hand-placed (x, row) of the packages, so that no arrow passes behind a box; a package not
listed here goes to the row of its rank, to the right."""

MODULES_ONLY = {"contract"}
"""Module names the table mentions for a restricted import ("`control` (its `contract` module
only)"), not packages."""

NOTES = {
    "sim": "mujoco; of control\nonly the contract",
    "robot": "Pinocchio",
    "report": "reads logs it is given",
    "play": "viser",
    "drivers": "UR, Franka, the\nplant in real time",
}


def read_table(doc: Path) -> dict[str, set[str]]:
    """``package -> packages it may import`` from the doc's ``| `pkg` | `a` `b` |`` rows."""
    table: dict[str, set[str]] = {}
    for line in doc.read_text().splitlines():
        m = re.match(r"^\|\s*`(\w+)`\s*\|\s*([^|]*)\|", line)
        if m:
            names = set(re.findall(r"`(\w+)`", m.group(2)))
            table[m.group(1)] = {n for n in names if n not in MODULES_ONLY}
    return table


def ranks(table: dict[str, set[str]]) -> dict[str, int]:
    """Longest chain of allowed imports from each package down to one that imports none."""
    memo: dict[str, int] = {}

    def rank(p: str) -> int:
        if p not in memo:
            memo[p] = 1 + max((rank(q) for q in table[p]), default=-1)
        return memo[p]

    return {p: rank(p) for p in table}


def reduction(table: dict[str, set[str]]) -> dict[str, set[str]]:
    """The allowed imports that are not implied by two or more others (p -> q with no r such
    that p may import r and r may import q)."""
    return {
        p: {q for q in deps if not any(q in table[r] for r in deps)} for p, deps in table.items()
    }


def draw(table: dict[str, set[str]], out: Path) -> None:
    rk = ranks(table)
    arrows = reduction(table)
    pos = {}
    extra: dict[int, int] = {}
    for p in sorted(table, key=lambda p: (rk[p], p)):
        if p in PLACES:
            x, r = PLACES[p]
        else:
            extra[rk[p]] = extra.get(rk[p], 0) + 1
            x, r = 4.0 + 2.2 * extra[rk[p]], rk[p]
        pos[p] = (x, 1.25 * r)
    xs = [x for x, _ in pos.values()]
    width = (max(xs) - min(xs)) / 2.6 + 1
    nrows = len({y for _, y in pos.values()})
    fig, ax = plt.subplots(figsize=(2.0 * width + 2.0, 1.05 * nrows + 1.2))
    ax.set_axis_off()
    box_w, box_h = 2.1, 0.5
    for p, deps in arrows.items():
        x0, y0 = pos[p]
        for q in sorted(deps):
            x1, y1 = pos[q]
            ax.add_patch(
                FancyArrowPatch(
                    (x0, y0 - box_h / 2),
                    (x1, y1 + box_h / 2),
                    arrowstyle="-|>",
                    mutation_scale=9,
                    lw=0.8,
                    color="#4a6fa5",
                    zorder=1,
                )
            )
    for p, (x, y) in pos.items():
        ax.add_patch(
            FancyBboxPatch(
                (x - box_w / 2, y - box_h / 2),
                box_w,
                box_h,
                boxstyle="round,pad=0.04",
                fc="#eef3fa",
                ec="#2b4a73",
                lw=1.0,
                zorder=2,
            )
        )
        label = p if p not in NOTES else f"{p}\n({NOTES[p]})"
        ax.text(x, y, label, ha="center", va="center", fontsize=9, zorder=3)
    xs = [x for x, _ in pos.values()]
    ys = [y for _, y in pos.values()]
    ax.set_xlim(min(xs) - 1.3, max(xs) + 1.3)
    ax.set_ylim(min(ys) - 0.9, max(ys) + 0.6)
    ax.text(
        min(xs) - 1.2,
        min(ys) - 0.75,
        "A package may import what the arrows lead to (docs/architecture.md). Every package "
        "may also import the base modules errors, _validate, _lazy, _progress, _jit.",
        fontsize=7.5,
        color="#444444",
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    with matplotlib.rc_context({"svg.hashsalt": "vfix-architecture", "svg.fonttype": "none"}):
        fig.savefig(out, bbox_inches="tight", metadata={"Date": None})
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "architecture.svg")
    args = ap.parse_args()
    draw(read_table(DOC), args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

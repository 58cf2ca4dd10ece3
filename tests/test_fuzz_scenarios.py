"""Fuzzing the scenario files: every mutant is refused cleanly or runs safely (issue 11).

Seeded mutations (tests/scenario_fuzz.py) of every built-in scenario, plus the targeted
mutations of the issue's list on one scenario per law family and fixture kind, are run with
``vfix run`` in-process (``main()``, 0.2 s simulated, no figures). Each case must either

* refuse cleanly: a non-zero exit code, no traceback, one ``vfix:`` line of at most 400
  characters (plus the ``vfix: error:`` prefix) naming the scenario file; or
* run safely: exit code 0, a finite log, peak TCP speed <= 1.5 m/s (from ``v_tcp``).

A run that completes but fails its checks (exit code 3, ``"status": "failed"``) counts as a
refusal and must name the file too; its log must be finite as well.
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from scenario_fuzz import mutants, run_case
from vfix.scenarios import builtin_scenario_names
from vfix.scenarios.scenario import _builtin_dir

TARGETED = (  # one per law family / fixture kind (+ the spline of paper-ex2)
    "table1-static-hard-path-dynamic",
    "table1-static-soft-surface-kinematic",
    "table2-static-hard-path-dynamic",
    "paper-ex2",
)
N_RANDOM = 3
SLOW_BUILD = ("paper-ex1",)  # ~1-4 s to build: fewer mutants


def _cases(name: str) -> list[tuple[str, dict]]:
    doc = tomllib.loads((_builtin_dir() / f"{name}.toml").read_text(encoding="utf-8"))
    seed = sum(map(ord, name))
    n = 1 if name in SLOW_BUILD else N_RANDOM
    out = list(mutants(doc, seed, n))
    targeted = len(out) - n
    return out if name in TARGETED else out[targeted:]


def check(outcome, file_stem: str) -> str | None:
    """None if the outcome is a clean refusal or a safe run, else what is wrong."""
    o = outcome
    if o.traceback:
        return f"traceback: {o.traceback.strip().splitlines()[-1]}"
    if o.code is None:
        return "no exit code"
    if o.code == 0:
        if not o.finite:
            return "exit 0 with a non-finite log"
        if not o.peak_speed <= 1.5:
            return f"exit 0 with peak TCP speed {o.peak_speed:.3g} m/s"
        return None
    if not o.message:
        return f"exit {o.code} without a message"
    if len(o.message) > 420:  # at most 400 characters plus the 'vfix: error: ' prefix
        return f"message of {len(o.message)} characters"
    if file_stem not in o.message and "--duration" not in o.message:
        return f"message does not name the file: {o.message[:200]}"
    if o.status in ("failed", "aborted") and not o.finite:
        return "non-finite log of a failed run"
    return None


@pytest.mark.parametrize("name", builtin_scenario_names())
def test_mutants_refuse_cleanly_or_run_safely(name, tmp_path):
    bad = []
    counts = {"refused": 0, "failed": 0, "ok": 0}
    for i, (label, doc) in enumerate(_cases(name)):
        o = run_case(label, doc, tmp_path / "w", duration=0.2)
        why = check(o, f"case{i}.toml")
        if why is not None:
            bad.append(f"{label}: {why}")
        counts["ok" if o.code == 0 else "failed" if o.status else "refused"] += 1
    assert not bad, f"{name}: {len(bad)} bad cases, {counts}:\n" + "\n".join(bad)
    assert sum(counts.values()) >= N_RANDOM or name in SLOW_BUILD

"""A fresh install's first ``vfix run``: what it compiles (issue 12, item 6).

One cold run of table1-static-hard-surface-dynamic in a subprocess with a private, empty
``NUMBA_CACHE_DIR`` and ``VFIX_COMPILE_LOG`` (vfix._jit's per-compilation records), then a
second run on the cache the first one left. Asserted: no vfix kernel is compiled for two
signatures (a second signature is a second full compile, e.g. a record field passed as a
NestedArray, a literal int, a read-only twin), the entries compiled from Python are only the
ones the run calls, and the second run compiles nothing (every compiled function is cached,
nothing is compiled per process). No timing is asserted: the seconds vary with the machine.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
SCENARIO = "table1-static-hard-surface-dynamic"

#: Stages of the law that only compiled code calls: compiled inside the sample kernels that
#: call them, never as entries of their own from Python (an entry is a separate compile unit
#: whose machine code a run would generate once more).
NOT_ENTRIES = (
    "vfix.control.law_kernels.nb_law_step",
    "vfix.control.law_kernels.nb_torque_stage",
    "vfix.control.law_kernels.nb_ends_rows",
    "vfix.control.sample_kernels.nb_law_sample",
)


def _run(out: Path, env: dict[str, str]) -> None:
    code = "import sys; from vfix.cli.main import main; sys.exit(main())"
    cmd = [sys.executable, "-c", code, "run", SCENARIO, "--out", str(out), "--force"]
    res = subprocess.run(
        [*cmd, "--quiet", "--no-figures"], env=env, capture_output=True, text=True, check=False
    )
    assert res.returncode == 0, res.stderr[-3000:]


def _records(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


@pytest.fixture(scope="module")
def first_and_second_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[list, list]:
    tmp = tmp_path_factory.mktemp("first_run")
    env = dict(os.environ)
    env["NUMBA_CACHE_DIR"] = str(tmp / "numba-cache")
    env["PYTHONPATH"] = str(SRC) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("NUMBA_DISABLE_JIT", None)
    env["VFIX_COMPILE_LOG"] = str(tmp / "first.jsonl")
    _run(tmp / "out1", env)
    env["VFIX_COMPILE_LOG"] = str(tmp / "second.jsonl")
    _run(tmp / "out2", env)
    return _records(tmp / "first.jsonl"), _records(tmp / "second.jsonl")


def test_the_first_run_compiles_each_vfix_kernel_for_one_signature(first_and_second_run):
    first, _ = first_and_second_run
    assert first, "a cold cache must compile (the log is empty)"
    signatures: dict[str, set[str]] = defaultdict(set)
    for rec in first:
        if rec["name"].startswith("vfix."):
            signatures[rec["name"]].add(rec["signature"])
    twice = {name: sorted(sigs) for name, sigs in signatures.items() if len(sigs) > 1}
    assert not twice, f"kernels compiled for more than one signature: {twice}"


def test_law_stages_are_not_entries(first_and_second_run):
    first, _ = first_and_second_run
    entries = {rec["name"] for rec in first if rec["depth"] == 0}
    # the fused sample kernel of the surface and the dynamic law is one of the run's entries
    assert any(name.startswith("vfix.control.sample_kernels.nb_sample") for name in entries), (
        sorted(entries)
    )
    assert not entries.intersection(NOT_ENTRIES), sorted(entries.intersection(NOT_ENTRIES))


def test_records_nest_under_their_entry(first_and_second_run):
    first, _ = first_and_second_run
    entries = {rec["name"] for rec in first if rec["depth"] == 0}
    for rec in first:
        assert rec["entry"] in entries, rec
        assert 0.0 <= rec["own_seconds"] <= rec["seconds"] + 1e-9, rec
        if rec["depth"] == 0:
            assert rec["entry"] == rec["name"], rec


def test_the_second_run_compiles_nothing(first_and_second_run):
    _, second = first_and_second_run
    assert second == [], sorted({rec["name"] for rec in second})

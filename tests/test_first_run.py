"""A fresh install's first ``vfix run``: what it compiles (issue 12, item 6).

One cold run of table1-static-hard-surface-dynamic in a subprocess with a private, empty
``NUMBA_CACHE_DIR`` and ``VFIX_COMPILE_LOG`` (vfix._jit's per-compilation records), then a
second run on the cache the first one left. Asserted: no vfix kernel is compiled for two
signatures (a second signature is a second full compile, e.g. a record field passed as a
NestedArray, a literal int, a read-only twin), the entries compiled from Python are only the
ones the run calls, and the second run compiles nothing (every compiled function is cached,
nothing is compiled per process). No timing is asserted: the seconds vary with the machine.

The cold run compiles the law in a compile-ahead child (vfix.scenarios.compile_ahead, whose
records carry ``"process": "compile-ahead 0"``) and the loop's other kernels in a dry loop;
one more cold run with ``VFIX_COMPILE_JOBS=1`` (all in one process) must write the same
log, and the child's entries must be compiled in the child only.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import Counter, defaultdict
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


def _env(cache: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["NUMBA_CACHE_DIR"] = str(cache)
    env["PYTHONPATH"] = str(SRC) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("NUMBA_DISABLE_JIT", None)
    env.pop("VFIX_COMPILE_JOBS", None)
    return env


@pytest.fixture(scope="module")
def first_run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The cold run (with its compile-ahead child) and the warm second run."""
    tmp = tmp_path_factory.mktemp("first_run")
    env = _env(tmp / "numba-cache")
    env["VFIX_COMPILE_LOG"] = str(tmp / "first.jsonl")
    _run(tmp / "out1", env)
    env["VFIX_COMPILE_LOG"] = str(tmp / "second.jsonl")
    _run(tmp / "out2", env)
    return tmp


@pytest.fixture(scope="module")
def first_and_second_run(first_run_dir: Path) -> tuple[list, list]:
    return _records(first_run_dir / "first.jsonl"), _records(first_run_dir / "second.jsonl")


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


@pytest.fixture(scope="module")
def serial_run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A cold run compiled in one process (``VFIX_COMPILE_JOBS=1``): no child, no dry loop."""
    tmp = tmp_path_factory.mktemp("serial_first_run")
    env = _env(tmp / "numba-cache")
    env["VFIX_COMPILE_JOBS"] = "1"
    env["VFIX_COMPILE_LOG"] = str(tmp / "serial.jsonl")
    _run(tmp / "out", env)
    return tmp


def test_the_compile_ahead_run_logs_what_a_serial_run_logs(first_run_dir, serial_run_dir):
    import numpy as np

    with (
        np.load(first_run_dir / "out1" / "log.npz") as a,
        np.load(serial_run_dir / "out" / "log.npz") as b,
    ):
        assert sorted(a.files) == sorted(b.files)
        for key in a.files:
            if key == "meta_json":  # holds the run's wall time
                continue
            assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape, key
            assert np.array_equal(a[key], b[key], equal_nan=a[key].dtype.kind in "fc"), key
    serial = _records(serial_run_dir / "serial.jsonl")
    assert serial and not any("process" in rec for rec in serial)


def test_the_child_compiles_the_law_and_nothing_compiles_it_again(first_and_second_run):
    first, _ = first_and_second_run
    child = [rec for rec in first if rec.get("process") == "compile-ahead 0"]
    run = [rec for rec in first if "process" not in rec]
    entries = {rec["name"] for rec in child if rec["depth"] == 0}
    assert {
        "vfix.control.sample_kernels.nb_law_ws",
        "vfix.control.sample_kernels.nb_sample",
    } <= entries, sorted(entries)
    # the law's kernels (the child's entries and what it compiled under them) load from the
    # cache in the run: none of them is compiled there again
    law = {
        (rec["name"], rec["signature"]) for rec in child if rec["name"].startswith("vfix.control.")
    }
    again = sorted(
        name for name, sig in law if (name, sig) in {(r["name"], r["signature"]) for r in run}
    )
    assert not again, again
    # and the run compiles each of its own entries once
    counts = Counter(rec["name"] for rec in run if rec["depth"] == 0)
    assert not [name for name, n in counts.items() if n > 1], counts

"""`vfix run` outputs never lie: staged and renamed, refused when unsafe, aborted runs saved.

Every test calls the CLI's ``main()`` in-process on a short run (0.05–0.15 s simulated) and
checks the exit code and the files on disk (``metrics.json`` status, ``log.npz`` samples).
"""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from vfix.cli import main as cli
from vfix.scenarios.scenario import Scenario
from vfix.sim.log import SimLog

SCENARIO = "table1-static-hard-path-kinematic"


def run(*args: str) -> int:
    return cli.main(["run", *args, "--quiet", "--no-figures"])


def metrics_of(out: Path) -> dict:
    return json.loads((out / "metrics.json").read_text())


def leftovers(parent: Path) -> list[str]:
    return [p.name for p in parent.iterdir() if ".vfix-" in p.name]


def test_ok_run_writes_status_ok_and_exit_0(tmp_path):
    out = tmp_path / "a"
    assert run(SCENARIO, "--out", str(out), "--duration", "0.05") == 0
    m = metrics_of(out)
    assert m["status"] == "ok" and m["reason"] == "" and m["failures"] == []
    log = SimLog.load(out)
    assert len(log) == 50 and log.meta["status"] == "ok"
    assert leftovers(tmp_path) == []


def test_existing_run_refused_without_force_replaced_with_force(tmp_path, capsys):
    out = tmp_path / "a"
    assert run(SCENARIO, "--out", str(out), "--duration", "0.05") == 0
    (out / "fig99_other_scenario.png").write_bytes(b"stale")
    before = (out / "log.npz").read_bytes()
    capsys.readouterr()
    assert run(SCENARIO, "--out", str(out), "--duration", "0.08") == 2
    err = capsys.readouterr().err
    assert "--force" in err and "Traceback" not in err
    assert (out / "log.npz").read_bytes() == before  # untouched
    assert run(SCENARIO, "--out", str(out), "--duration", "0.08", "--force") == 0
    assert len(SimLog.load(out)) == 80
    assert not (out / "fig99_other_scenario.png").exists()  # no figures of another run
    assert leftovers(tmp_path) == []


def test_foreign_directory_and_file_and_empty_out_refused(tmp_path, capsys):
    foreign = tmp_path / "home"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("precious")
    assert run(SCENARIO, "--out", str(foreign), "--duration", "0.05", "--force") == 2
    assert (foreign / "thesis.tex").read_text() == "precious"
    assert sorted(p.name for p in foreign.iterdir()) == ["thesis.tex"]
    afile = tmp_path / "f"
    afile.write_text("x")
    assert run(SCENARIO, "--out", str(afile), "--duration", "0.05") == 2
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert run(SCENARIO, "--out", "", "--duration", "0.05") == 2
    finally:
        os.chdir(cwd)
    err = capsys.readouterr().err
    assert "--out must name a directory" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f", "home"]


def test_unwritable_location_refused_before_simulating(tmp_path, monkeypatch, capsys):
    built = []
    orig = Scenario.build
    monkeypatch.setattr(Scenario, "build", lambda self, seed=None: built.append(1) or orig(self))
    # /proc refuses new directories even for root; a path below a file is never creatable
    (tmp_path / "file").write_text("x")
    for out in ("/proc/vfix-out/run", str(tmp_path / "file" / "run")):
        assert run(SCENARIO, "--out", out, "--duration", "0.05") == 2
        assert "cannot write the output" in capsys.readouterr().err
    if os.geteuid() != 0:  # a read-only directory (root ignores the mode bits)
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        try:
            assert run(SCENARIO, "--out", str(ro / "run"), "--duration", "0.05") == 2
        finally:
            ro.chmod(0o755)
    assert built == []  # nothing was built, let alone simulated


def test_write_error_leaves_previous_run_and_no_partial_files(tmp_path, monkeypatch, capsys):
    out = tmp_path / "a"
    assert run(SCENARIO, "--out", str(out), "--duration", "0.05") == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def full_disk(self, path, compress=False):
        Path(path).write_bytes(b"trunc")  # a truncated file, as a full disk leaves it
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(SimLog, "save", full_disk)
    capsys.readouterr()
    assert run(SCENARIO, "--out", str(out), "--duration", "0.05", "--force") == 3
    err = capsys.readouterr().err
    assert "No space left on device" in err and "Traceback" not in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert leftovers(tmp_path) == []


class _Interrupting:
    """A controller wrapper that raises (or signals) at sample ``at``."""

    def __init__(self, inner, at, action):
        self.inner, self.at, self.action, self.k = inner, at, action, 0
        self.command_mode = inner.command_mode
        self.mode_names = getattr(inner, "mode_names", ())

    def reset(self, q, dq, t=0.0):
        self.inner.reset(q, dq, t)

    def step(self, q, dq, w, t):
        self.k += 1
        if self.k == self.at:
            self.action()
        return self.inner.step(q, dq, w, t)

    def telemetry(self):
        return self.inner.telemetry()


def _raise(exc):
    def f():
        raise exc

    return f


def _sigterm():
    os.kill(os.getpid(), signal.SIGTERM)


@pytest.mark.parametrize(
    ("action", "code", "reason"),
    [
        (_raise(KeyboardInterrupt()), 130, "SIGINT"),
        (_sigterm, 143, "SIGTERM"),
        (_raise(ZeroDivisionError("float division by zero")), 3, "ZeroDivisionError"),
    ],
)
def test_interrupt_while_simulating_saves_partial_log_as_aborted(
    tmp_path, monkeypatch, action, code, reason
):
    orig = Scenario.build

    def build(self, seed=None):
        b = orig(self, seed)
        b.supervisor = _Interrupting(b.loop_controller, 40, action)  # what vfix run steps
        return b

    monkeypatch.setattr(Scenario, "build", build)
    out = tmp_path / "a"
    before = signal.getsignal(signal.SIGTERM)
    assert run(SCENARIO, "--out", str(out), "--duration", "0.1") == code
    m = metrics_of(out)
    assert m["status"] == "aborted" and reason in m["reason"] and m["aborted_phase"] == "simulate"
    log = SimLog.load(out)
    assert len(log) == 39  # the samples completed before the interrupt
    assert log.meta["status"] == "aborted"
    assert np.all(np.isfinite(log.q))
    assert leftovers(tmp_path) == []
    assert signal.getsignal(signal.SIGTERM) is before  # the caller's handler restored


def test_interrupt_before_and_after_simulating(tmp_path, monkeypatch):
    out = tmp_path / "a"

    def interrupted_build(self, seed=None):
        raise KeyboardInterrupt

    with monkeypatch.context() as mp:
        mp.setattr(Scenario, "build", interrupted_build)
        assert run(SCENARIO, "--out", str(out), "--duration", "0.05") == 130
    assert not out.exists() and leftovers(tmp_path) == []
    # while writing the figures: log and metrics saved as aborted, no (truncated) figure left
    import vfix.report.figures as figs

    def interrupted_figures(built, log, out_dir):
        (Path(out_dir) / "fig1_half.pdf").write_bytes(b"%PDF-trunc")
        raise KeyboardInterrupt

    monkeypatch.setattr(figs, "write_figures", interrupted_figures)
    code = cli.main(["run", SCENARIO, "--out", str(out), "--duration", "0.05", "--quiet"])
    assert code == 130
    m = metrics_of(out)
    assert m["status"] == "aborted" and m["aborted_phase"] == "write"
    assert "figures" not in m
    assert sorted(p.name for p in out.iterdir()) == ["log.npz", "metrics.json"]
    assert len(SimLog.load(out)) == 50


def test_failed_run_status_failed_and_exit_3(tmp_path, capsys):
    # joint torques limited to 1.25 x the gravity torque at the start pose (+0.5 N m): plausible
    # before the run, but the servo cannot also overcome friction and move the arm; the run
    # completes, the servo sits at its torque limit: a failed run
    src = Path(cli.__file__).parents[1] / "scenarios" / "builtin" / f"{SCENARIO}.toml"
    from vfix.scenarios import load_scenario

    built = load_scenario(src).build()
    limits = 1.25 * np.abs(built.robot.gravity(built.q0)) + 0.5
    text = src.read_text().replace(
        "[plant]\n", f"[plant]\ntorque_limits = {[round(float(x), 3) for x in limits]}\n"
    )
    f = tmp_path / "weak.toml"
    f.write_text(text)
    out = tmp_path / "a"
    assert run(str(f), "--out", str(out), "--duration", "0.15") == 3
    m = metrics_of(out)
    assert m["status"] == "failed"
    checks = {x["check"] for x in m["failures"]}
    assert "torque_limit" in checks
    log = SimLog.load(out)
    assert np.all(np.abs(log.tau) <= limits + 1e-6)
    assert np.mean(np.any(np.abs(log.tau) >= limits * (1 - 1e-6), axis=1)) > 0.5
    assert "FAILED" in capsys.readouterr().err


def test_torque_limits_below_gravity_at_the_start_are_refused_before_running(tmp_path, capsys):
    # 1 N m cannot hold the arm up at its start pose: refused (exit 2), nothing simulated
    src = Path(cli.__file__).parents[1] / "scenarios" / "builtin" / f"{SCENARIO}.toml"
    f = tmp_path / "weak.toml"
    f.write_text(src.read_text().replace("[plant]\n", "[plant]\ntorque_limits = 1.0\n"))
    out = tmp_path / "a"
    assert run(str(f), "--out", str(out), "--duration", "0.15") == 2
    err = capsys.readouterr().err
    line = [ln for ln in err.splitlines() if ln.startswith("vfix:")][-1]
    assert "weak.toml" in line and "plant.torque_limits" in line and "gravity" in line
    assert len(line) <= 420 and "Traceback" not in err
    assert not out.exists()

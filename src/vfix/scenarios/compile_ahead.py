"""Compile a first run's kernels in parallel: child processes for the law, a dry loop here.

numba compiles single-threaded, and a fresh install's first ``vfix run`` spends most of its
time compiling (README, "The first run after installing"). On a cold cache
(:func:`vfix._cache.cache_is_cold`) :func:`vfix.scenarios.run.run_scenario` therefore splits
the compilation over processes:

* a child process, started before the scenario is built (:meth:`CompileAhead.start`), builds
  the same scenario's robot and law (:func:`vfix.scenarios.scenario.build_controller`: no
  plant, no supervisor, no plausibility check) and compiles the law's kernels
  (:func:`compile_controller`): first its whole-sample kernel
  (``controller.compile_ahead``), which needs no projection, then its reset at the start
  configuration and one sample. A forbidden region's laws are split over two children,
  started once the scenario is built (the region's own kernels, which building it compiles
  here, then load from the cache instead of being compiled twice): the region's reset
  (front end, initial law) and its surface and vertex laws in the first, its edge laws in
  the second;
* this process meanwhile builds the scenario and checks it (the projections of
  :mod:`vfix.scenarios.plausibility`), then runs :func:`dry_run`: the scenario built again
  with a stand-in for the law, :data:`DRY_SAMPLES` samples, which compiles the kernels of
  the plant, the supervisor, the observer, the operator and the runner;
* then it waits for the children (:meth:`CompileAhead.wait`, one line on stderr) and runs
  the simulation, in which numba's dispatchers load the children's kernels from the on-disk
  cache instead of compiling them (numba looks a new signature up in the cache first).

The results are those of a serial run: the same machine code, loaded instead of compiled,
on objects the dry loop never touched. The children are best effort: one that fails, is
killed or cannot start leaves the run to compile in-process what the cache lacks (as without
them), with nothing said beyond the usual compile notice. The children write no progress bar
and no notice (their output goes nowhere); with ``VFIX_COMPILE_LOG`` set they append their
compilations to the same file. numba writes each cache file to a temporary name and renames
it into place (``os.replace``), so no process ever loads a half-written file.

``VFIX_COMPILE_JOBS`` bounds the processes compiling at once, this one included (default 3;
``1`` switches it all off, ``2`` allows one child). Nothing of this happens on a warm cache.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from vfix.control.contract import ControllerBase

__all__ = [
    "DRY_SAMPLES",
    "JOBS_ENV",
    "WAIT_S",
    "CompileAhead",
    "compile_controller",
    "compile_jobs",
    "dry_run",
]

logger = logging.getLogger(__name__)

JOBS_ENV = "VFIX_COMPILE_JOBS"
"""Environment variable: the processes a cold first run may compile in at once, the run
included (default 3; 1: no child process)."""

DEFAULT_JOBS = 3

DRY_SAMPLES = 40
"""Samples of :func:`dry_run`'s loop (the supervisor's model-residual observer first updates
after ``residual_every`` = 10 samples)."""

WAIT_S = 900.0
"""Longest wait for the children [s]; then they are stopped and the run compiles in-process."""


def compile_jobs() -> int:
    """The value of ``VFIX_COMPILE_JOBS`` (default 3; anything but an integer >= 1 counts as
    the default)."""
    text = os.environ.get(JOBS_ENV, "").strip()
    try:
        jobs = int(text)
    except ValueError:
        return DEFAULT_JOBS
    return jobs if jobs >= 1 else DEFAULT_JOBS


class CompileAhead:
    """The compile-ahead children of one run (module docstring).

    Args:
        sc: the loaded :class:`vfix.scenarios.scenario.Scenario`.
        seed, robot: as given to ``vfix run`` (None: the file's).
        parts: the shares the law's kernels are split into, one child each.

    Attributes:
        processes: the ``subprocess.Popen`` of each child started.
        started: ``time.perf_counter()`` at construction [s].
    """

    def __init__(self, sc: Any, seed: int | None, robot: str | None, parts: int) -> None:
        self._args = [str(sc.file), "" if seed is None else str(seed), robot or ""]
        self.parts = int(parts)
        self.processes: list[subprocess.Popen[bytes]] = []
        self.started = time.perf_counter()

    @classmethod
    def start(cls, sc: Any, seed: int | None, robot: str | None) -> CompileAhead | None:
        """Start the first child for the loaded scenario ``sc``, or None: the cache is warm,
        ``VFIX_COMPILE_JOBS`` is 1 (as in the children themselves), a manifold is fitted to
        data (its fit and cache belong to the run), or the child cannot start."""
        jobs = compile_jobs()
        if jobs < 2:
            return None
        data = sc.data if isinstance(sc.data, dict) else {}
        manifolds = data.get("manifold", [])
        if not isinstance(manifolds, list) or any(
            isinstance(m, dict) and m.get("type") == "fit" for m in manifolds
        ):
            return None
        from vfix import _cache

        if not _cache.cache_is_cold():
            return None
        if data.get("kind") == "forbidden_region":  # its children start once it is built
            return cls(sc, seed, robot, parts=2 if jobs >= 3 else 1)
        ahead = cls(sc, seed, robot, parts=1)
        return ahead if ahead._launch(0) else None

    def start_rest(self) -> None:
        """Start the children not started yet (once the scenario is built: a forbidden
        region's children then load its region's kernels, which the build compiled)."""
        for part in range(len(self.processes), self.parts):
            self._launch(part)

    def _launch(self, part: int) -> bool:
        """Start the child of ``part``; False if it cannot start (the run compiles its part)."""
        import vfix

        env = dict(os.environ)
        env[JOBS_ENV] = "1"  # a child starts no child
        # the child imports this very vfix (also when it was put on sys.path by hand)
        src = str(Path(vfix.__file__).resolve().parent.parent)
        env["PYTHONPATH"] = os.pathsep.join([src, *filter(None, [env.get("PYTHONPATH")])])
        code = "from vfix.scenarios.compile_ahead import _child; _child()"
        try:
            process = subprocess.Popen(
                [sys.executable, "-c", code, *self._args, str(part), str(self.parts)],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                env=env,
            )
        except OSError as exc:
            logger.debug("no compile-ahead child: %s", exc)
            return False
        self.processes.append(process)
        return True

    def wait(self, quiet: bool = False) -> bool:
        """Wait for the children to finish; unless ``quiet`` or all have finished, say so on
        stderr first. Returns True if every child compiled what it meant to (exit code 0)."""
        if not quiet and any(p.poll() is None for p in self.processes):
            sys.stderr.write(
                "vfix: waiting for the kernels compiled alongside "
                f"({time.perf_counter() - self.started:.0f} s so far)\n"
            )
            sys.stderr.flush()
        deadline = self.started + WAIT_S
        t0 = time.perf_counter()
        ok = True
        try:
            for p in self.processes:
                try:
                    code = p.wait(timeout=max(deadline - time.perf_counter(), 0.0))
                except subprocess.TimeoutExpired:
                    p.kill()
                    code = p.wait()
                if code != 0:
                    logger.debug("a compile-ahead child exited with %s", code)
                ok = ok and code == 0
        except BaseException:  # Ctrl-C while waiting: do not leave the children behind
            self.cancel()
            raise
        from vfix._jit import note_wait

        note_wait(time.perf_counter() - t0)  # compile time, for the notice's "~N s"
        return ok

    def cancel(self) -> None:
        """Stop the children still running (the run ended before it needed them)."""
        for p in self.processes:
            if p.poll() is None:
                p.kill()
                p.wait()


def compile_controller(controller: Any, q0: Any, part: int = 0, parts: int = 1) -> None:
    """Compile share ``part`` of ``parts`` of ``controller``'s kernels: its
    ``compile_ahead(q0, part, parts)`` if it has one (a manifold law: its whole-sample kernel;
    a forbidden region: the laws of its states), then, for part 0, its reset at ``q0`` at rest
    and one sample with no wrench, through the methods the runner calls (:func:`vfix.sim.run`).
    """
    q0 = np.asarray(q0, dtype=np.float64)
    ahead = getattr(controller, "compile_ahead", None)
    if ahead is not None:
        ahead(q0, part, parts)
    if part == 0:
        dq0 = np.zeros_like(q0)
        controller.reset(q0, dq0, 0.0)
        controller.step_sensor(q0, dq0, np.zeros(6), 0.0)


def _child(argv: list[str] | None = None) -> None:
    """A child's main: ``argv`` = [scenario file, seed or "", robot or "", part, parts]."""
    argv = sys.argv[1:] if argv is None else argv
    from vfix._jit import compile_notice
    from vfix.scenarios.scenario import build_controller, load_scenario

    file, seed, robot, part, parts = argv
    # the records, for VFIX_COMPILE_LOG, marked as this child's
    with compile_notice(enabled=False, log_fields={"process": f"compile-ahead {part}"}):
        sc = load_scenario(file)
        _robot, controller, q0 = build_controller(sc, int(seed) if seed else None, robot or None)
        compile_controller(controller, q0, int(part), int(parts))


class _Idle(ControllerBase):
    """The law's stand-in in :func:`dry_run`: commands zero, keeps no state."""

    def __init__(self, law: Any) -> None:
        self.robot = law.robot
        self.command_mode = law.command_mode
        self._zero = np.zeros(int(law.robot.nq))
        # the runner logs last_wrench: a read-only view for the laws that return one (the
        # log kernel is compiled per array type, so the dry loop passes the law's)
        w = getattr(law, "last_wrench", None)
        self._read_only = isinstance(w, np.ndarray) and not w.flags.writeable

    @property
    def last_wrench(self) -> np.ndarray:
        w = self._wrench_used
        if self._read_only and w.flags.writeable:
            w = w.view()
            w.flags.writeable = False
        return w

    @last_wrench.setter
    def last_wrench(self, value: np.ndarray) -> None:
        self._wrench_used = value

    def reset(self, q: np.ndarray, dq: np.ndarray, t: float = 0.0) -> None:
        pass

    def step(self, q: np.ndarray, dq: np.ndarray, wrench: np.ndarray, t: float) -> np.ndarray:
        return self._zero.copy()

    def telemetry(self) -> dict[str, Any]:
        return {"mode": 0}


def dry_run(sc: Any, seed: int | None, robot: str | None) -> bool:
    """Compile the kernels of the loop around the law while the children compile the law's:
    build the scenario again (:func:`vfix.scenarios.scenario.build_dry`: its own robot,
    plant, operator and supervisor, the law replaced by a stand-in that commands zero) and
    run :data:`DRY_SAMPLES` samples of it. Nothing of the run itself is touched; log messages
    and warnings of the dry loop are dropped. Returns False if it failed (then the run
    compiles what it missed when it needs it)."""
    from vfix.scenarios.scenario import build_dry

    previous = logging.root.manager.disable
    logging.disable(logging.CRITICAL)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            built = build_dry(sc, _Idle, seed, robot)
            built.duration = DRY_SAMPLES * float(built.plant.dt)
            built.simulate()
    except Exception as exc:  # best effort: the run itself reports its own errors
        logging.disable(previous)
        logger.debug("the compile-ahead dry loop stopped: %s", exc)
        return False
    finally:
        logging.disable(previous)
    return True

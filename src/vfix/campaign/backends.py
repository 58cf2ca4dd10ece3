"""Where trials run: in this process, a local process pool, or a Ray cluster.

Every backend calls the same :func:`vfix.campaign.trial.run_trial_remote` on the same
:class:`~vfix.campaign.trial.TrialTask` objects and hands each result to ``on_result`` as soon
as it arrives (in completion order). A worker process that dies (a segfault in a native
library, out of memory) is recorded as status ``"error"`` for the trials it had; the campaign
goes on with a fresh pool.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from vfix.campaign.trial import TrialTask, run_trial_remote
from vfix.errors import ConfigurationError, MissingDependency

__all__ = ["BACKENDS", "run_tasks"]

logger = logging.getLogger(__name__)

BACKENDS = ("local", "ray")

Callback = Callable[[dict[str, Any]], None]


def _error_result(task: TrialTask, reason: str) -> dict[str, Any]:
    return {
        "trial": int(task.trial),
        "seed": None,
        "point": task.spec.point_of(task.trial),
        "status": "error",
        "reason": reason,
        "metric": task.metric,
        "value": None,
        "bound": task.spec.bound,
        "figures": {},
        "drawn": {},
        "wall_s": 0.0,
        "sim_s": 0.0,
    }


def _worker_init() -> None:
    # one BLAS/numba thread per worker: the pool is the parallelism
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def _run_inline(tasks: list[TrialTask], on_result: Callback) -> None:
    for task in tasks:
        on_result(run_trial_remote(task))


def _run_pool(tasks: list[TrialTask], workers: int, on_result: Callback) -> None:
    ctx = multiprocessing.get_context("spawn")
    queue = list(reversed(tasks))
    while queue:
        with ProcessPoolExecutor(
            max_workers=workers, mp_context=ctx, initializer=_worker_init
        ) as pool:
            running: dict[Any, TrialTask] = {}
            broken = False
            while (queue or running) and not broken:
                while queue and len(running) < 2 * workers:
                    task = queue.pop()
                    running[pool.submit(run_trial_remote, task)] = task
                done, _ = wait(list(running), return_when=FIRST_COMPLETED)
                for fut in done:
                    task = running.pop(fut)
                    try:
                        on_result(fut.result())
                    except BrokenProcessPool as exc:
                        broken = True
                        on_result(_error_result(task, f"worker process died: {exc}"))
            if broken:
                # the pool is unusable; the other in-flight trials are retried in a new pool
                logger.warning("a worker process died; restarting the pool")
                queue.extend(reversed(list(running.values())))
                pool.shutdown(wait=False, cancel_futures=True)


def _run_ray(
    tasks: list[TrialTask], workers: int, address: str | None, on_result: Callback
) -> None:
    try:
        import ray
    except ImportError as exc:
        raise MissingDependency(
            "the Ray backend needs ray: pip install 'vfix[ray]' (or use --backend local)"
        ) from exc
    started = False
    # ray.init installs process-wide SIGINT/SIGTERM handlers; a library call must leave the
    # caller's handlers as it found them, so they are restored after ray.shutdown
    saved = _signal_handlers()
    if not ray.is_initialized():
        env = {"env_vars": {"PYTHONPATH": os.environ.get("PYTHONPATH", "")}}
        if address:
            ray.init(address=address, runtime_env=env, log_to_driver=False)
        else:
            ray.init(
                num_cpus=workers,
                include_dashboard=False,
                runtime_env=env,
                log_to_driver=False,
                configure_logging=False,
            )
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(run_trial_remote)
        capacity = int(ray.cluster_resources().get("CPU", workers)) if address else workers
        window = max(2 * capacity, 2)
        queue = list(reversed(tasks))
        running: dict[Any, TrialTask] = {}
        while queue or running:
            while queue and len(running) < window:
                task = queue.pop()
                running[remote.remote(task)] = task
            ready, _ = ray.wait(list(running), num_returns=1)
            for ref in ready:
                task = running.pop(ref)
                try:
                    on_result(ray.get(ref))
                except Exception as exc:
                    on_result(_error_result(task, f"Ray task failed: {type(exc).__name__}: {exc}"))
    finally:
        if started:
            ray.shutdown()
            _restore_signal_handlers(saved)


def _signal_handlers() -> dict[int, Any]:
    """The current SIGINT/SIGTERM handlers (empty off the main thread, where they cannot be
    set)."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}


def _restore_signal_handlers(saved: dict[int, Any]) -> None:
    for s, handler in saved.items():
        if handler is not None:
            signal.signal(s, handler)


def run_tasks(
    tasks: Iterable[TrialTask],
    on_result: Callback,
    *,
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
) -> None:
    """Run the trials and call ``on_result(result)`` for each as it finishes.

    Args:
        tasks: the trials.
        on_result: called in this process with each :func:`~vfix.campaign.trial.run_trial`
            result (completion order).
        workers: parallel trials (local: processes; ``1`` runs the trials in this process;
            Ray without ``address``: the local instance's CPUs).
        backend: ``"local"`` or ``"ray"``.
        address: Ray cluster address (``"auto"``, ``"ray://host:10001"``, ...); None starts a
            local Ray instance for the campaign and stops it afterwards.

    Raises:
        ConfigurationError: unknown backend or workers < 1.
        MissingDependency: ``backend="ray"`` without ray installed.
    """
    if backend not in BACKENDS:
        raise ConfigurationError(
            f"backend must be one of {list(BACKENDS)}, got {backend!r}",
            name="backend",
            value=backend,
        )
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigurationError(
            f"workers must be an integer >= 1, got {workers!r}", name="workers", value=workers
        )
    tasks = list(tasks)
    if not tasks:
        return
    if backend == "ray":
        _run_ray(tasks, workers, address, on_result)
    elif workers == 1:
        _run_inline(tasks, on_result)
    else:
        _run_pool(tasks, min(workers, len(tasks)), on_result)

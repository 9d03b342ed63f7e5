"""Where a job's tasks run: local worker processes or Ray tasks, behind one interface.

A task is a plain function of JSON-able arguments (a diagram spec goes as YAML text: a
`DiagramSpec` does not pickle -- `MultibodyPlantConfig` refuses) and returns a JSON-able dict.
`Executor.Map(function, tasks)` yields (task index, result) as tasks finish; an exception in a
task comes back as an `{"error": ..., "traceback": ...}` result, so a job goes on.

- `local`: a `ProcessPoolExecutor` of `workers` processes started with "spawn" (a fresh
  interpreter per worker: no state inherited from the parent's Drake or threads). Workers are
  replaced after `tasks_per_worker` tasks each (the tasks run in rounds of workers x
  tasks_per_worker on a fresh pool): a process that builds diagram after diagram grows,
  because a Drake 1.51 diagram holding Python systems is never freed (measured: a collector
  worker reached 12 GB after about 80 episodes and was killed for memory; one tall_grass trial
  run again and again in one process adds 250 MB each time), a fresh one does not. If a
  worker dies anyway, every task that was in flight in that pool is tried once more, alone on
  a fresh worker, so that only the task that kills its worker again comes back as an error.
  On Ctrl-C or SIGTERM the workers are stopped at once, which fails every queued task with the
  pool: no task starts or finishes after the signal.
- `ray`: `ray.init()` on this machine (or `address` for a cluster), one Ray task per task,
  `num_cpus=1` each, a Ray worker retired after `tasks_per_worker` tasks (`max_calls`). Ray
  is an optional extra: `pip install -e ".[ray]"`.

Each worker gets `worker_threads` threads (default 1) for OpenMP, OpenBLAS, MKL and Mesa's
llvmpipe rasterizer (the environment variables they read at start-up): with as many workers as
cores, libraries that each start a thread per core oversubscribe the machine. Measured on two
cores, two 20 s tall_grass NAUTS simulations side by side: 13.2 and 13.1 s of simulation wall
time with the libraries' defaults, 10.6 and 12.3 s with one thread each; the logs are bit
for bit the same. A single-worker job of at most `tasks_per_worker` tasks runs in the calling
process and leaves it as it is; a longer one runs in one worker process at a time, retired as
above, with the caller's thread settings (it would otherwise grow without bound: a 50-trial
LaND campaign on one worker reached 5.8 GB after about 20 trials).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os
import traceback
from collections.abc import Callable, Iterator, Sequence

from nauts_drake.io import UserInputError

EXECUTORS = ("local", "ray")
MAX_WORKERS_PER_CORE = 2
"""Local workers are capped at this many per core (measured: 24 collector workers on two
cores made 26 processes, 4 GB in 40 s, and ran slower than one)."""
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                    "LP_NUM_THREADS")
"""What numpy's BLAS, torch (OpenMP) and Mesa's llvmpipe read for their thread counts."""


class ExecutorError(UserInputError):
    """Executor settings that cannot run (unknown kind, no workers, Ray missing)."""


def _Guarded(function: Callable[[dict], dict], task: dict) -> dict:
    try:
        return function(task)
    except Exception as e:  # a failed task is a result, not the end of the job
        return {"error": f"{type(e).__name__}: {e}", "traceback": traceback.format_exc()}


class Executor:
    def __init__(self, kind: str = "local", workers: int = 1, address: str | None = None,
                 tasks_per_worker: int = 8, worker_threads: int | None = 1):
        if kind not in EXECUTORS:
            raise ExecutorError(f"--executor {kind}: unknown; expected one of {EXECUTORS}")
        if workers < 1:
            raise ExecutorError(f"--workers {workers}: must be >= 1")
        cores = os.cpu_count() or 1
        if kind == "local" and workers > MAX_WORKERS_PER_CORE * cores:
            raise ExecutorError(f"--workers {workers}: this machine has {cores} cores; local "
                                f"workers beyond {MAX_WORKERS_PER_CORE * cores} only slow each "
                                "other down and each holds a simulation in memory (use "
                                "--executor ray for a cluster)")
        if worker_threads is not None and worker_threads < 1:
            raise ExecutorError(f"worker_threads {worker_threads}: must be >= 1 (or None: the "
                                "libraries' defaults)")
        if kind == "ray" and address:
            _CheckRayAddress(address)  # before any work: Ray itself would retry without end
        self.kind, self.workers, self.address = kind, workers, address
        self.tasks_per_worker = tasks_per_worker
        self.worker_environment = ({} if worker_threads is None else
                                   {name: str(worker_threads) for name in THREAD_VARIABLES})

    def Map(self, function: Callable[[dict], dict], tasks: Sequence[dict]
            ) -> Iterator[tuple[int, dict]]:
        if not tasks:
            return
        if self.kind == "ray":
            yield from self._MapRay(function, tasks)
            return
        if self.workers == 1 and len(tasks) <= self.tasks_per_worker:
            for k, task in enumerate(tasks):
                yield k, _Guarded(function, task)
            return
        # One worker stands in for the calling process: it keeps the caller's thread settings.
        environment = {} if self.workers == 1 else self.worker_environment
        yield from self._MapProcesses(function, tasks, environment)

    def _MapProcesses(self, function, tasks, environment):
        # Rounds of workers x tasks_per_worker tasks, each on a fresh pool: Python 3.11's own
        # `max_tasks_per_child` can deadlock when a worker retires (CPython gh-115634).
        context = multiprocessing.get_context("spawn")
        todo = list(range(len(tasks)))
        suspects: list[int] = []  # tasks that were in flight when a pool broke
        round_size = self.workers * self.tasks_per_worker
        while todo:
            now, todo = todo[:round_size], todo[round_size:]
            for k, result in self._Round(function, tasks, now, self.workers, context,
                                         environment):
                if result is None:
                    suspects.append(k)
                else:
                    yield k, result
        for k in suspects:  # each alone on a fresh worker: only the culprit fails again
            for _, result in self._Round(function, tasks, [k], 1, context, environment):
                yield k, result if result is not None else {
                    "error": "a worker process died running this task (out of memory?)",
                    "traceback": ""}

    @staticmethod
    def _Round(function, tasks, indices, workers, context, environment):
        """(index, result) for each task of one pool; result None when the pool broke."""
        with (_Environment(environment),  # spawned workers inherit it; this process is set up
              cf.ProcessPoolExecutor(workers, mp_context=context, initializer=_DieWithParent,
                                     initargs=(os.getpid(),)) as pool):
            futures = {pool.submit(_Guarded, function, tasks[k]): k for k in indices}
            try:
                for future in cf.as_completed(futures):
                    try:
                        result = future.result()
                    except cf.process.BrokenProcessPool:
                        result = None
                    yield futures[future], result
            except BaseException:
                # Ctrl-C or SIGTERM: no task may start or finish after it. Stop the workers: the
                # broken pool then fails every queued task (a task cut short leaves only temp
                # files, which a resume removes). Futures are not cancelled first: Python 3.11's
                # pool thread then raises InvalidStateError marking them broken.
                for process in list(getattr(pool, "_processes", {}).values()):
                    process.terminate()
                raise

    def _MapRay(self, function, tasks):
        try:
            import ray
        except ImportError as e:
            raise ExecutorError("--executor ray needs Ray: pip install -e \".[ray]\"") from e
        if not ray.is_initialized():
            try:
                ray.init(address=self.address, num_cpus=None if self.address else self.workers,
                         include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
            except (ConnectionError, RuntimeError, ValueError) as e:  # auth, version, address
                first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
                raise ExecutorError(f"--address {self.address}: Ray refused the connection "
                                    f"({first}); check the address and the cluster's "
                                    "authentication (RAY_AUTH_TOKEN)") from e
        # max_calls retires a Ray worker after tasks_per_worker tasks, as the local pools do:
        # a Drake diagram with Python systems is never freed (docs/reliability.md#the-soak).
        remote = ray.remote(num_cpus=1, max_calls=self.tasks_per_worker,
                            runtime_env={"env_vars": self.worker_environment})(_Guarded)
        pending = {remote.remote(function, task): k for k, task in enumerate(tasks)}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    yield pending.pop(ref), ray.get(ref)
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise


def _DieWithParent(parent: int) -> None:
    """A local worker's first act: ask the kernel to kill it when the job's main process dies
    (Linux's parent-death signal), so that a `kill -9` of the job leaves no worker behind and
    no queued task starts after it; and exit at once if the parent is already gone."""
    import ctypes
    import signal

    with contextlib.suppress(OSError, AttributeError):  # not Linux: the pool's own checks stay
        pr_set_pdeathsig = 1
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL)
    if os.getppid() != parent:
        os._exit(1)


RAY_CONNECT_TIMEOUT_S = 10.0
"""How long a Ray cluster address may take to answer before the job is refused."""


def _CheckRayAddress(address: str) -> None:
    """Refuses, in one line and within `RAY_CONNECT_TIMEOUT_S`, a cluster address where
    nothing answers (Ray itself retries such an address without end)."""
    import socket

    if address == "auto":
        return  # Ray finds the local cluster itself, or says it found none
    target = address.split("://", 1)[-1]
    host, _, port = target.rpartition(":")
    if not host or not port.isdigit():
        raise ExecutorError(f"--address {address}: expected HOST:PORT (or ray://HOST:PORT, or "
                            "auto)")
    try:
        socket.create_connection((host, int(port)), timeout=RAY_CONNECT_TIMEOUT_S).close()
    except OSError as e:
        reason = "timed out" if isinstance(e, TimeoutError) else e.strerror or str(e)
        raise ExecutorError(f"--address {address}: nothing answers there ({reason}); is the "
                            "Ray cluster running?") from e


@contextlib.contextmanager
def _Environment(variables: dict[str, str]):
    """`os.environ` with `variables` set, restored on exit."""
    saved = {name: os.environ.get(name) for name in variables}
    os.environ.update(variables)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value

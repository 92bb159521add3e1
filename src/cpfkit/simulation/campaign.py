"""The Monte Carlo campaign engine: batches of runs on Dask distributed, or in one process.

:func:`run_campaign` splits the run ids ``0 .. runs - 1`` into batches and
sends each batch to a Dask worker (:func:`run_batch`): by default to a
``LocalCluster`` of one single-threaded worker process per core, which the
campaign starts and closes, or to an existing scheduler. A worker builds the
generated C library of the scenario's law once, or finds it in its build
cache (keyed by the hash of its sources, see
:func:`~cpfkit.codegen.build.build_library`), keeps it loaded for every later
batch, and runs each run in C (:func:`~cpfkit.simulation.run_check.check_run`).

Run k's draws depend only on (seed, k) (:func:`~cpfkit.simulation.montecarlo.draw_run`)
and its integration only on its draws, so the records are the same whatever
the number of workers, the batch size or the scheduler; they are returned
sorted by run id. ``engine="loop"`` runs the same batches in this process,
without Dask (the baseline of the benchmark).
"""

from __future__ import annotations

import logging
import math
import multiprocessing
import os
import re
import signal
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cpfkit.errors import CpfkitError
from cpfkit.simulation.montecarlo import RunDraw, draw_run, draw_runs, run_scenario
from cpfkit.simulation.run_check import FAILURES, OUTCOMES, RunRecord, check_run
from cpfkit.simulation.scenario import Scenario
from cpfkit.symbolic.control_law import PathFollowingLaw
from cpfkit.symbolic.path_family import PathFamily

__all__ = ["ENGINES", "KERNEL_CHOICES", "CampaignError", "CampaignResult", "batch_ids",
           "check_address", "common_kernels", "kernel_of", "replay_run", "run_batch",
           "run_campaign", "worst_order"]

ENGINES = ("dask", "loop")
#: Seconds to wait for an external scheduler to answer.
CONNECT_TIMEOUT = 10.0
#: Batches per worker (at least): small enough for load balance and progress, large enough
#: that the per-task overhead of Dask (about 1 ms) stays far below a batch's run time.
BATCHES_PER_WORKER = 8
#: Most runs in one batch.
MAX_BATCH = 200
_ADDRESS = re.compile(r"^(tcp|tls)://[A-Za-z0-9.\-\[\]:]+:\d{1,5}$")
#: Rank of each outcome when choosing the worst runs: failures first.
_SEVERITY = {name: k for k, name in enumerate(
    ("diverged", "v2_rise", "not_converged", "coarse_step", "outside_prop2", "speed_crossing",
     "converged"))}

#: Dask settings of the LocalCluster: its workers' statistical profiler samples every thread's
#: stack every 10 ms under the GIL, which made a run about 50 % slower (measured), so it is off.
#: Its nannies also start workers with MALLOC_TRIM_THRESHOLD_=65536, which turns off glibc's
#: adaptive thresholds: every run's arrays were then mapped and unmapped afresh, and a run in a
#: worker took 25 % longer than in this process (measured), so the workers keep glibc's defaults.
_DASK_CONFIG = {"distributed.worker.profile.enabled": False,
                "distributed.admin.system-monitor.gil.enabled": False,
                "distributed.nanny.pre-spawn-environ": {"OMP_NUM_THREADS": 1,
                                                        "MKL_NUM_THREADS": 1,
                                                        "OPENBLAS_NUM_THREADS": 1}}

#: Loggers silenced while a stopped campaign closes its cluster.
_QUIET_LOGGERS = ("distributed", "asyncio", "tornado")

#: ``--kernel`` choices: the scalar C, a batched kernel, or the widest this CPU (every
#: worker of a cluster) runs.
KERNEL_CHOICES = ("scalar", "generic", "avx2", "avx512", "auto")

Progress = Callable[[int, int, int], None]
"""``progress(runs_done, runs_total, failures_so_far)``, called as batches finish."""


class CampaignError(CpfkitError, RuntimeError):
    """The campaign cannot run: the scheduler cannot be reached, a worker failed."""


@dataclass(frozen=True)
class CampaignResult:
    """The runs of a campaign, sorted by run id.

    Attributes
    ----------
    scenario : Scenario
        The base scenario (its ``campaign`` holds the ranges and tolerances).
    seed : int
        The campaign seed.
    draws : tuple of RunDraw
    records : tuple of RunRecord
    wall_time : float
        Seconds from the first batch sent to the last result received (the
        cluster's start and stop excluded).
    startup_time : float
        Seconds to start the cluster (or connect to it) and warm the build cache.
    workers : int
        Worker processes (threads, on an external cluster) that ran batches.
    engine : str
        ``"dask"`` or ``"loop"``.
    scheduler : str
        The scheduler's address, ``"local"`` for a LocalCluster, ``""`` for the loop.
    batch_size : int
    kernel : str
        What integrated the runs: ``"scalar"``, ``"generic"``, ``"avx2"`` or ``"avx512"``.
    """

    scenario: Scenario
    seed: int
    draws: tuple[RunDraw, ...]
    records: tuple[RunRecord, ...]
    wall_time: float
    startup_time: float
    workers: int
    engine: str
    scheduler: str
    batch_size: int
    kernel: str = "scalar"

    @property
    def runs(self) -> int:
        """Number of runs."""
        return len(self.records)

    def counts(self) -> dict[str, int]:
        """Runs per outcome, every one of :data:`~cpfkit.simulation.run_check.OUTCOMES` listed."""
        counted = Counter(r.outcome for r in self.records)
        return {name: counted.get(name, 0) for name in OUTCOMES}

    def failures(self) -> tuple[int, ...]:
        """Ids of the runs that contradict Propositions 1-2 (diverged, V2 rose, not converged)."""
        return tuple(r.run for r in self.records if r.outcome in FAILURES)

    @property
    def passed(self) -> bool:
        """Whether no run failed."""
        return not self.failures()

    def worst(self, count: int = 10) -> tuple[RunRecord, ...]:
        """The ``count`` worst runs (see :func:`worst_order`)."""
        return tuple(sorted(self.records, key=worst_order)[:count])


def worst_order(record: RunRecord) -> tuple[Any, ...]:
    """Sort key, worst first: failures, then the longest settling, then the largest |N|.

    Examples
    --------
    >>> from dataclasses import replace
    >>> from cpfkit.simulation.run_check import RunRecord
    >>> a = RunRecord(0, "converged", True, 12.0, 40.0, 1.0, 2.0, 0, 0, True, 0.0, None, True,
    ...               True, True, 1e-6, 0.01)
    >>> b = replace(a, run=1, settling_time=30.0)
    >>> c = replace(a, run=2, outcome="not_converged", converged=False, settling_time=None)
    >>> [r.run for r in sorted([a, b, c], key=worst_order)]
    [2, 1, 0]
    """
    settled = math.inf if record.settling_time is None else record.settling_time
    return (_SEVERITY[record.outcome], -settled, -record.peak_N, record.run)


def batch_ids(runs: int, batch_size: int) -> list[range]:
    """Run ids ``0 .. runs - 1`` in consecutive batches of at most ``batch_size``.

    Examples
    --------
    >>> batch_ids(5, 2)
    [range(0, 2), range(2, 4), range(4, 5)]
    """
    return [range(k, min(k + batch_size, runs)) for k in range(0, runs, batch_size)]


def _library(law: PathFollowingLaw, family: PathFamily, cache: str | None) -> Any:
    """The double library of ``law`` and ``family``, loaded once per process."""
    from cpfkit.simulation.c_backend import fleet_library

    return fleet_library(law, family, cache)


def _warm(law: PathFollowingLaw, family: PathFamily, cache: str | None, batched: bool
          ) -> tuple[str, tuple[str, ...]]:
    """Load the library of ``law`` in this worker (and its batch library, if ``batched``);
    what ``client.run`` returns: the library's path, and the batched kernels this worker's
    CPU runs (none for a fleet whose code has no vector form, or if not ``batched``).

    A worker of the LocalCluster also ignores SIGINT from then on: Ctrl-C reaches the
    whole process group, and it is the command that closes the cluster, not each worker
    with a KeyboardInterrupt of its own.
    """
    if multiprocessing.parent_process() is not None:  # a process the LocalCluster spawned
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        except ValueError:  # not the worker's main thread: keep its handler
            pass
    path = str(_library(law, family, cache).path)
    if not batched:
        return path, ()
    from cpfkit.codegen.batch import load_batch_library
    from cpfkit.codegen.vector import VectorCodegenError

    try:
        return path, load_batch_library(law, family, cache).kernels()
    except VectorCodegenError:
        return path, ()


def common_kernels(kernel: str, workers: Mapping[str, Sequence[str]]) -> tuple[str, ...]:
    """The batched kernels every worker runs, from each worker's own (``_warm``'s report).

    On a cluster of mixed machines ``auto`` takes the widest of them, so that every batch
    runs the same kernel wherever it lands; a kernel asked for by name must run on every
    worker.

    Raises
    ------
    CampaignError
        If ``kernel`` is a batched kernel that some worker does not run, naming them.

    Examples
    --------
    >>> common_kernels("auto", {"tcp://a:1": ("generic", "avx2", "avx512"),
    ...                         "tcp://b:1": ("generic", "avx2")})
    ('generic', 'avx2')
    """
    from cpfkit.codegen.batch import KERNELS

    common = tuple(k for k in KERNELS if all(k in own for own in workers.values()))
    if kernel in KERNELS and kernel not in common:
        lacking = "; ".join(f"{address} runs {', '.join(('scalar', *own))}"
                            for address, own in sorted(workers.items()) if kernel not in own)
        raise CampaignError(f"--kernel {kernel} is not run by every worker ({lacking}); use "
                            f"--kernel auto for the widest they all run")
    return common


def kernel_of(scenario: Scenario, kernel: str, cache: str | None = None,
              available: Sequence[str] | None = None) -> str:
    """The kernel that runs ``scenario``'s campaign: ``kernel``, with ``auto`` resolved.

    ``auto`` is the widest batched kernel of ``available`` (default: the kernels this CPU
    runs, :meth:`BatchLibrary.kernels`; on a cluster, :func:`common_kernels`), or
    ``scalar`` when the fleet's code has no vector form (a curve family) or none is
    available.

    Raises
    ------
    CampaignError
        For an unknown kernel, one not available, or a batched one for a fleet whose
        code has no vector form.
    """
    if kernel not in KERNEL_CHOICES:
        raise CampaignError(f"--kernel must be one of {', '.join(KERNEL_CHOICES)}, "
                            f"got {kernel!r}")
    if kernel == "scalar":
        return kernel
    from cpfkit.codegen.batch import load_batch_library
    from cpfkit.codegen.vector import VectorCodegenError

    try:
        batch = load_batch_library(scenario.law, scenario.family, cache)
    except VectorCodegenError as exc:
        if kernel == "auto":
            return "scalar"
        raise CampaignError(f"--kernel {kernel}: this fleet's code has no vector form "
                            f"({exc}); use --kernel scalar") from None
    runs = batch.kernels() if available is None else tuple(available)
    if kernel == "auto":
        return runs[-1] if runs else "scalar"
    if kernel not in runs:
        raise CampaignError(f"--kernel {kernel} is not supported by this CPU (it runs "
                            f"{', '.join(('scalar', *runs))})")
    return kernel


def run_batch(scenario: Scenario, seed: int, ids: Sequence[int], cache: str | None = None,
              kernel: str = "scalar") -> list[tuple[RunDraw, RunRecord]]:
    """Draw and check the runs ``ids`` (what one Dask task does) with ``kernel``.

    ``kernel`` is ``"scalar"`` (one run at a time, ``check_run``) or a batched kernel
    (``"generic"``, ``"avx2"``, ``"avx512"``: W runs at a time, ``check_batch``). A run's
    draw depends on (seed, id) alone, and its lane never changes its numbers.
    """
    library = _library(scenario.law, scenario.family, cache)
    draws = draw_runs(scenario, seed, ids)
    if kernel == "scalar":
        return [(draw, check_run(run_scenario(scenario, draw), library, k)[0])
                for draw, k in zip(draws, ids, strict=True)]
    from cpfkit.codegen.batch import WIDTHS, load_batch_library
    from cpfkit.simulation.batch_check import check_batch

    batch = load_batch_library(scenario.law, scenario.family, cache)
    width = WIDTHS[kernel]
    out: list[tuple[RunDraw, RunRecord]] = []
    for lo in range(0, len(draws), width):
        group = draws[lo:lo + width]
        checked = check_batch([run_scenario(scenario, d) for d in group],
                              [d.run for d in group], batch, kernel, library)
        out.extend((d, record) for d, (record, _) in zip(group, checked, strict=True))
    return out


def check_address(address: str) -> str:
    """A scheduler address ``tcp://host:port`` (or ``tls://``), else :class:`CampaignError`."""
    if not isinstance(address, str) or not _ADDRESS.match(address):
        raise CampaignError(f"--scheduler must be an address tcp://host:port, got {address!r}")
    return address


def run_campaign(scenario: Scenario, runs: int, seed: int, *, workers: int | None = None,
                 scheduler: str | None = None, engine: str = "dask",
                 batch_size: int | None = None, progress: Progress | None = None,
                 cache: str | Path | None = None, kernel: str = "scalar") -> CampaignResult:
    """Run a campaign of ``runs`` random starts of ``scenario`` (see the module).

    Parameters
    ----------
    scenario : Scenario
        The base scenario; its ``campaign`` gives the ranges and tolerances.
    runs : int
        Number of runs (ids 0 .. runs - 1).
    seed : int
        The campaign seed.
    workers : int, optional
        Worker processes of the LocalCluster (default: one per core).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:port``).
    engine : {"dask", "loop"}
        ``"loop"`` runs the batches in this process, without Dask.
    batch_size : int, optional
        Runs per batch (default: about :data:`BATCHES_PER_WORKER` batches per worker).
    progress : callable, optional
        ``progress(done, total, failures)``.
    cache : path, optional
        Build cache of the C library (default: each worker's own,
        :func:`~cpfkit.codegen.build.cache_dir`).
    kernel : {"scalar", "generic", "avx2", "avx512", "auto"}
        What integrates the runs (see :func:`kernel_of`); the result names the one used.

    Raises
    ------
    CampaignError
        If the scheduler cannot be reached, or a worker fails.
    """
    if engine not in ENGINES:
        raise CampaignError(f"engine must be one of {ENGINES}, got {engine!r}")
    scenario.campaign.check_horizon(scenario.duration)
    cache_arg = None if cache is None else str(Path(cache).resolve())
    started = time.perf_counter()
    # Build here once: the local workers find the library in the cache.
    _library(scenario.law, scenario.family, cache_arg)
    if engine == "loop":
        kernel = kernel_of(scenario, kernel, cache_arg)
        size = batch_size or max(1, min(MAX_BATCH, runs))
        t0 = time.perf_counter()
        pairs: list[tuple[RunDraw, RunRecord]] = []
        failures = 0
        for ids in batch_ids(runs, size):
            batch = run_batch(scenario, seed, ids, cache_arg, kernel)
            pairs.extend(batch)
            failures += sum(r.outcome in FAILURES for _, r in batch)
            if progress is not None:
                progress(len(pairs), runs, failures)
        return _result(scenario, seed, pairs, time.perf_counter() - t0, t0 - started, 1,
                       "loop", "", size, kernel)
    # the name, and a batched kernel's vector form, checked before any cluster starts; the
    # kernel itself is chosen from what the workers run
    from cpfkit.codegen.batch import KERNELS

    kernel_of(scenario, kernel, cache_arg, available=KERNELS)
    return _run_dask(scenario, runs, seed, workers, scheduler, batch_size, progress, cache_arg,
                     started, kernel)


def _run_dask(scenario: Scenario, runs: int, seed: int, workers: int | None,
              scheduler: str | None, batch_size: int | None, progress: Progress | None,
              cache: str | None, started: float, kernel: str) -> CampaignResult:
    import dask.config
    import distributed  # noqa: F401 - registers its defaults before they are overridden

    with ExitStack() as stack:
        # Every Dask server (the scheduler here, the workers) keeps scratch files under
        # dask's temporary-directory: a directory of this campaign, removed after the cluster.
        scratch = stack.enter_context(tempfile.TemporaryDirectory(prefix="cpfkit-dask-"))
        stack.enter_context(dask.config.set({**_DASK_CONFIG, "temporary-directory": scratch}))
        try:
            client = _client(stack, workers, scheduler)
            count = sum(client.nthreads().values())
            if count < 1:
                raise CampaignError(f"the scheduler {scheduler} has no workers")
            size = batch_size or max(1, min(MAX_BATCH, math.ceil(runs / (BATCHES_PER_WORKER
                                                                          * count))))
            base = client.scatter(scenario, broadcast=True)
            # every worker imports cpfkit and loads the libraries before the clock starts,
            # and says which batched kernels its CPU runs
            reports = client.run(_warm, scenario.law, scenario.family, cache,
                                 kernel != "scalar")
            available = common_kernels(kernel, {a: own for a, (_, own) in reports.items()})
            kernel = kernel_of(scenario, kernel, cache, available=available)
            t0 = time.perf_counter()
            pairs = _gather(client, base, runs, seed, size, cache, progress, kernel)
            wall = time.perf_counter() - t0
        except BaseException:
            # Stopped (an error, SIGINT, SIGTERM): the cluster is closed mid-flight, and what
            # its scheduler and workers log about lost connections is noise, not the cause.
            for name in _QUIET_LOGGERS:
                stack.callback(logging.getLogger(name).setLevel,
                               logging.getLogger(name).level)
                logging.getLogger(name).setLevel(logging.CRITICAL + 1)
            raise
    return _result(scenario, seed, pairs, wall, t0 - started, count, "dask",
                   scheduler or "local", size, kernel)


def _client(stack: ExitStack, workers: int | None, scheduler: str | None) -> Any:
    """A Dask client on ``scheduler``, or on a LocalCluster that ``stack`` closes.

    A SIGINT or SIGTERM while the LocalCluster starts is acted on once it has started,
    so that ``stack`` closes it.
    """
    from distributed import Client, LocalCluster

    if scheduler is not None:
        check_address(scheduler)
        try:
            return stack.enter_context(Client(scheduler, timeout=CONNECT_TIMEOUT))
        except OSError as exc:
            raise CampaignError(f"--scheduler {scheduler} cannot be reached within "
                                f"{CONNECT_TIMEOUT:g} s: {exc}") from None
    with _signals_deferred():  # a cluster half started could not be closed
        cluster = stack.enter_context(LocalCluster(
            n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
            dashboard_address=":0", worker_dashboard_address=None,
            silence_logs=logging.CRITICAL))
        return stack.enter_context(Client(cluster))


@contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM until the block ends, then act on the first that came.

    In the main thread only (elsewhere signals are not delivered to Python anyway).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(signum)
        if callable(handler):
            previous[signum] = handler
            signal.signal(signum, lambda number, frame: caught.append(number))
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if caught:
            previous[caught[0]](caught[0], None)


def _gather(client: Any, base: Any, runs: int, seed: int, size: int, cache: str | None,
            progress: Progress | None, kernel: str) -> list[tuple[RunDraw, RunRecord]]:
    """Submit every batch and collect the results as they come."""
    from distributed import as_completed

    futures = [client.submit(run_batch, base, seed, list(ids), cache, kernel, pure=False)
               for ids in batch_ids(runs, size)]
    pairs: list[tuple[RunDraw, RunRecord]] = []
    failures = 0
    try:
        for future in as_completed(futures):
            batch = future.result()
            pairs.extend(batch)
            failures += sum(r.outcome in FAILURES for _, r in batch)
            if progress is not None:
                progress(len(pairs), runs, failures)
    except CpfkitError:
        raise
    except Exception as exc:  # a worker died or raised: name it, never a traceback
        raise CampaignError(f"a Dask worker failed: {type(exc).__name__}: {exc}") from None
    return pairs


def _result(scenario: Scenario, seed: int, pairs: list[tuple[RunDraw, RunRecord]],
            wall: float, startup: float, workers: int, engine: str, scheduler: str,
            size: int, kernel: str) -> CampaignResult:
    pairs.sort(key=lambda p: p[1].run)
    return CampaignResult(scenario=scenario, seed=seed, draws=tuple(d for d, _ in pairs),
                          records=tuple(r for _, r in pairs), wall_time=wall,
                          startup_time=startup, workers=workers, engine=engine,
                          scheduler=scheduler, batch_size=size, kernel=kernel)


def replay_run(scenario: Scenario, seed: int, run: int, cache: str | Path | None = None,
               kernel: str = "scalar") -> tuple[RunDraw, RunRecord, Any]:
    """Run ``run`` of the campaign alone: its draw, record and trajectory.

    The record is the campaign's, number for number (the same draws, the same
    C library and kernel, the same chunks; a batched kernel runs it alone in a padded
    batch, and a lane never changes a run's numbers), but for ``wall_time``.
    """
    from cpfkit.simulation.run_check import as_result

    scenario.campaign.check_horizon(scenario.duration)
    cache_arg = None if cache is None else str(Path(cache).resolve())
    library = _library(scenario.law, scenario.family, cache_arg)
    kernel = kernel_of(scenario, kernel, cache_arg)
    draw = draw_run(scenario, seed, run)
    single = run_scenario(scenario, draw)
    if kernel == "scalar":
        record, trajectory = check_run(single, library, run, keep_trajectory=True)
    else:
        from cpfkit.codegen.batch import load_batch_library
        from cpfkit.simulation.batch_check import check_batch

        batch = load_batch_library(scenario.law, scenario.family, cache_arg)
        ((record, trajectory),) = check_batch([single], [run], batch, kernel, library,
                                              keep_trajectory=True)
    return draw, record, as_result(single, trajectory, record.wall_time)

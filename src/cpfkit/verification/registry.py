"""A registry of the paper's claims, each checked exactly (sympy) or by sampling (CasADi).

A claim has an id (``"V1"``), the paper's equation number, a method and a
check. Checks receive a :class:`VerifyContext` (gains, the law under test,
sample count, seed) and return whether the claim held and a detail line.
Results are plain data (:class:`ClaimResult`); formatting them is the job of
:mod:`cpfkit.reports.verification`.

The claims are independent, so :func:`run_claims` can check them in worker
processes (``jobs > 1``) and :class:`ClaimRun` can do so in the background
while the caller does other work. A claim that reuses the cached work of
another (V2 reuses the exact residuals of V1) names it in ``shares``; the two
then run in the same worker, one after the other. The results are the same
whatever the number of workers, and always come back in the requested order.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
import time
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from importlib import import_module
from types import TracebackType
from typing import TYPE_CHECKING, Literal

from cpfkit.errors import CpfkitError
from cpfkit.symbolic.gains import Gains

if TYPE_CHECKING:
    from cpfkit.symbolic.control_law import PathFollowingLaw

__all__ = [
    "CLAIMS",
    "Claim",
    "ClaimError",
    "ClaimResult",
    "ClaimRun",
    "Outcome",
    "VerifyContext",
    "claim",
    "default_jobs",
    "run_claims",
]

Method = Literal["exact", "sampled", "exact+sampled"]


class ClaimError(CpfkitError, ValueError):
    """A claim request is invalid (an unknown id, a bad number of jobs), or its worker
    processes failed."""


def _paper_law() -> PathFollowingLaw:
    # Imported on demand: the law brings sympy and CasADi, which the registry itself does
    # not need (worker processes start importing them while the parent sets up).
    from cpfkit.symbolic.control_law import PathFollowingLaw

    return PathFollowingLaw()


@dataclass(frozen=True)
class VerifyContext:
    """What a claim check may depend on.

    Attributes
    ----------
    gains : Gains
        Gains used by sampled checks (exact checks keep the gains symbolic).
    law : PathFollowingLaw
        The law under test; a mutant subclass must make some claim fail.
    samples : int
        Number of random states of sampled checks (at least 10,000 by default).
    seed : int
        Seed of the random generator, so runs are reproducible.
    """

    gains: Gains = field(default_factory=Gains)
    law: PathFollowingLaw = field(default_factory=_paper_law)
    samples: int = 10_000
    seed: int = 20050608


@dataclass(frozen=True)
class Outcome:
    """What a check returns: whether the claim held and one line of evidence."""

    passed: bool
    detail: str


@dataclass(frozen=True)
class Claim:
    """A checkable statement of the paper.

    Attributes
    ----------
    id, equation, method, statement : str
    check : callable
        ``check(context) -> Outcome``.
    shares : str or None
        The id of an earlier claim whose cached intermediate results this
        check reuses; both run in the same worker process.
    cost : float
        Rough seconds the check takes; only the order in which worker
        processes take the claims (longest first) depends on it.
    """

    id: str
    equation: str
    method: Method
    statement: str
    check: Callable[[VerifyContext], Outcome]
    shares: str | None = None
    cost: float = 0.2


@dataclass(frozen=True)
class ClaimResult:
    """The result of checking one claim; keys match ``cpfkit verify --format json``."""

    id: str
    equation: str
    method: str
    passed: bool
    detail: str
    seconds: float

    def as_dict(self) -> dict[str, object]:
        """Return the result as a JSON-ready ``dict``."""
        return {"id": self.id, "equation": self.equation, "method": self.method,
                "passed": self.passed, "detail": self.detail, "seconds": self.seconds}


#: Modules whose import registers claims, in report order (:func:`report_order`).
_CLAIM_MODULES = ("cpfkit.verification.path_following", "cpfkit.verification.curves",
                  "cpfkit.verification.linearisation", "cpfkit.verification.coordination",
                  "cpfkit.verification.closed_loop_jacobian")

#: Registered claims by id, in registration order.
CLAIMS: dict[str, Claim] = {}


def claim(id: str, equation: str, method: Method, statement: str, *,
          shares: str | None = None, cost: float = 0.2
          ) -> Callable[[Callable[[VerifyContext], Outcome]], Callable[[VerifyContext], Outcome]]:
    """Register the decorated check as claim ``id`` (see :class:`Claim` for the options)."""

    def register(check: Callable[[VerifyContext], Outcome]) -> Callable[[VerifyContext], Outcome]:
        if id in CLAIMS:
            raise ClaimError(f"claim id {id!r} is registered twice")
        if shares is not None and shares not in CLAIMS:
            raise ClaimError(f"claim {id!r} shares the work of {shares!r}, which is not "
                             "registered before it")
        CLAIMS[id] = Claim(id, equation, method, statement, check, shares, cost)
        return check

    return register


def _load_claims() -> None:
    # Importing the modules registers their claims.
    for name in _CLAIM_MODULES:
        import_module(name)


def _check(cid: str, context: VerifyContext) -> ClaimResult:
    c = CLAIMS[cid]
    start = time.perf_counter()
    outcome = c.check(context)
    return ClaimResult(c.id, c.equation, c.method, bool(outcome.passed), outcome.detail,
                       round(time.perf_counter() - start, 3))


def _check_group(ids: tuple[str, ...], context: VerifyContext) -> list[ClaimResult]:
    """Check ``ids`` one after the other in this process (the task of a worker)."""
    _load_claims()
    return [_check(cid, context) for cid in ids]


def report_order() -> list[str]:
    """Every registered claim id in report order: by module of :data:`_CLAIM_MODULES`, then
    in the order each module registers them (whichever module was imported first)."""
    rank = {name: k for k, name in enumerate(_CLAIM_MODULES)}
    return sorted(CLAIMS, key=lambda c: rank.get(CLAIMS[c].check.__module__, len(rank)))


def _requested(ids: Iterable[str] | None) -> list[str]:
    _load_claims()
    wanted = report_order() if ids is None else list(dict.fromkeys(ids))
    unknown = [i for i in wanted if i not in CLAIMS]
    if unknown:
        raise ClaimError(f"claim must be one of {', '.join(report_order())}; got "
                         f"{', '.join(unknown)}")
    return wanted


def _groups(wanted: list[str]) -> list[tuple[str, ...]]:
    """The requested claims as worker tasks: sharing claims together, longest first."""
    groups: dict[str, list[str]] = {}
    for cid in wanted:
        root = cid
        while CLAIMS[root].shares is not None:
            root = CLAIMS[root].shares  # type: ignore[assignment]
        groups.setdefault(root, []).append(cid)
    order = report_order()
    tasks = [tuple(sorted(g, key=order.index)) for g in groups.values()]
    return sorted(tasks, key=lambda g: -sum(CLAIMS[c].cost for c in g))


def default_jobs() -> int:
    """The number of CPUs this process may use (the default number of worker processes)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def _start_worker() -> None:
    # Ctrl-C reaches the whole process group; the parent alone handles it and ends the pool.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _load_claims()


_BROKEN = ("the worker processes that check the claims ended before their work was done. "
           "Worker processes are started with 'spawn', which imports the main module again: "
           "a script that calls cpfkit.run or run_claims(jobs > 1) must do so under "
           "`if __name__ == \"__main__\":`. Or pass jobs=1 to check the claims in this "
           "process")


class ClaimRun:
    """Claims being checked, in worker processes when ``jobs > 1``.

    Used as a context manager: on entry the worker processes start (they
    import the claims while this process validates the request) and take the
    claims, longest first; :meth:`results` waits for them; leaving the block
    ends every worker process (at once, on an exception). With ``jobs == 1``
    :meth:`results` checks the claims in this process.

    The workers are started with the ``spawn`` method (a fresh interpreter,
    safe in a multi-threaded parent), so a script that uses ``jobs > 1`` must
    guard its entry point with ``if __name__ == "__main__":``, as for any
    :mod:`multiprocessing` code; without the guard the workers fail to start
    and :meth:`results` raises :class:`ClaimError` saying so.

    Parameters
    ----------
    ids : iterable of str, optional
        Claim ids (all by default); unknown ids raise :class:`ClaimError`
        on entry.
    context : VerifyContext, optional
    jobs : int, optional
        Worker processes (default :func:`default_jobs`, at most one per
        requested claim).
        A context that cannot be sent to another process (a law defined in a
        test function, say) is checked in this process.

    Examples
    --------
    >>> with ClaimRun(["S1", "C3"], jobs=1) as run:
    ...     [r.passed for r in run.results()]
    [True, True]
    """

    def __init__(self, ids: Iterable[str] | None = None, context: VerifyContext | None = None,
                 jobs: int | None = None) -> None:
        jobs = default_jobs() if jobs is None else jobs
        if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
            raise ClaimError(f"jobs must be an integer >= 1, got {jobs!r}")
        self._ids: list[str] | None = None if ids is None else list(ids)
        self._context = context
        self.jobs = jobs if self._ids is None else max(1, min(jobs, len(self._ids)))
        self._tasks: list[tuple[str, ...]] = []
        self._pool: ProcessPoolExecutor | None = None
        self._pending: list[Future[list[ClaimResult]]] = []
        self._results: list[ClaimResult] | None = None
        self._started = 0.0
        self._finished: list[float] = []

    @property
    def in_background(self) -> bool:
        """Whether the claims are being checked in worker processes (after entry)."""
        return self._pool is not None

    @property
    def seconds(self) -> float | None:
        """Wall time of checking the claims; None before :meth:`results`.

        In worker processes it runs from entry to the end of the last task (the
        claims overlap whatever the caller did meanwhile); in this process, it
        is the time :meth:`results` spent on them.
        """
        if self._results is None or not self._finished:
            return None
        return max(self._finished) - self._started

    def _task_done(self, _: object) -> None:
        # Called in the executor's manager thread when a task completes.
        self._finished.append(time.perf_counter())

    def __enter__(self) -> ClaimRun:
        self._started = time.perf_counter()
        if self.jobs > 1 and getattr(multiprocessing.current_process(), "_inheriting", False):
            # A worker that is importing an unguarded main module again: fail before making
            # a pool of its own, whose semaphores would outlive it (the parent then reports
            # the broken pool, and the resource tracker has nothing to clean up).
            raise ClaimError(_BROKEN)
        if self.jobs > 1:
            self._pool = ProcessPoolExecutor(self.jobs, multiprocessing.get_context("spawn"),
                                             initializer=_start_worker)
            # Start every worker now, so that they import while this process sets up.
            for _ in range(self.jobs):
                self._pool.submit(_load_claims)
        try:
            self._ids = _requested(self._ids)
            self._context = self._context or VerifyContext()
            self._tasks = _groups(self._ids)
            if self._pool is not None and not _picklable(self._context):
                self._end_pool(terminate=True)
            if self._pool is not None:
                self._pending = [self._pool.submit(_check_group, task, self._context)
                                 for task in self._tasks]
                for future in self._pending:
                    future.add_done_callback(self._task_done)
        except BrokenProcessPool:
            self._end_pool(terminate=True)
            raise ClaimError(_BROKEN) from None
        except BaseException:
            self._end_pool(terminate=True)
            raise
        return self

    def results(self) -> list[ClaimResult]:
        """Wait for the claims and return their results in the requested order.

        Raises
        ------
        ClaimError
            Outside the ``with`` block, or if the worker processes died (see
            the class notes on scripts).
        """
        if self._results is None:
            if self._context is None:
                raise ClaimError("ClaimRun.results() is called inside its with block")
            if self._pool is None:
                context = self._context
                self._started = time.perf_counter()  # in this process the claims start now
                done = [r for task in self._tasks for r in _check_group(task, context)]
                self._finished.append(time.perf_counter())
            else:
                try:
                    done = [r for pending in self._pending for r in pending.result()]
                except BrokenProcessPool:
                    raise ClaimError(_BROKEN) from None
            by_id = {r.id: r for r in done}
            self._results = [by_id[cid] for cid in self._ids or ()]
        return self._results

    def _end_pool(self, terminate: bool) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        if terminate:
            # The executor has no public way to stop a task that runs: end its processes,
            # then let its manager thread, which waits for them too, see them go; joining
            # that thread first means every child has been reaped when this returns.
            processes = list(getattr(pool, "_processes", {}).values())
            manager = getattr(pool, "_executor_manager_thread", None)
            pool.shutdown(wait=False, cancel_futures=True)
            for process in processes:
                process.terminate()
            if manager is not None:
                manager.join()
            for process in processes:
                process.join()
        pool.shutdown(wait=True)

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._end_pool(terminate=self._results is None)


def _picklable(context: VerifyContext) -> bool:
    try:
        pickle.dumps(context)
    except (pickle.PicklingError, AttributeError, TypeError):
        return False
    return True


def run_claims(ids: Iterable[str] | None = None, context: VerifyContext | None = None,
               jobs: int = 1) -> list[ClaimResult]:
    """Check the claims ``ids`` (all by default) and return their results.

    Parameters
    ----------
    ids : iterable of str, optional
        Claim ids, e.g. ``["V1", "D1"]``. Unknown ids raise :class:`ClaimError`.
    context : VerifyContext, optional
        Gains, law, samples and seed.
    jobs : int, optional
        Worker processes (default 1: this process). The results do not
        depend on it.

    Returns
    -------
    list of ClaimResult
        In the order requested (registration order by default).

    Examples
    --------
    >>> [r.passed for r in run_claims(["S1"])]
    [True]
    """
    with ClaimRun(ids, context, jobs) as claims:
        return claims.results()

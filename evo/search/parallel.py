"""Parallel and distributed evaluation of configurations (SPEC §4, §6: "the same scenario
spec gives the same bits on any machine and any number of workers"; docs/search.md
"Parallel evaluation").

Workers run the pure function :func:`evo.fitness.fitness.score` on configs of any
estimator family (for racing, :func:`sums_one`: a config's per-scenario sums on one rung's
scenarios, :mod:`evo.search.racing`). Scenario frames are never
shipped: a task carries only the small, hashable scenario *specs*, and each worker process
simulates a spec the first time it meets it and keeps the result in a module-level cache
keyed by ``spec.key()`` (and the label); a scenario source computes its key once. :func:`evo.fitness.scenario.simulate` is a pure
function of the spec, so a worker's copy is bit-identical to everyone else's; building it
costs milliseconds against the seconds of one evaluation.

Backends:

- ``n_jobs=1``: evaluated in this process, no pool.
- ``"loky"`` (default), ``"multiprocessing"``, ``"threading"``: one ``joblib.Parallel``
  is opened as a context manager for the whole search, so its workers (and their caches
  and compiled kernels) are reused across generations.
- ``"dask"``: a ``distributed.Client`` on ``scheduler`` (an address such as
  ``tcp://host:8786``), or on a ``LocalCluster(n_workers=n_jobs, threads_per_worker=1,
  processes=True)`` when none is given; each call is one future (``client.map``, keys not
  derived from the arguments: ``pure=False``) and ``client.gather`` returns them in order.
  Not joblib's dask backend: its ``Parallel`` call waits forever when a task fails on the
  scheduler's side (``KilledWorker``, after the workers running it died
  ``distributed.scheduler.allowed-failures`` + 1 times; joblib 1.6, distributed 2026.11),
  where ``gather`` raises, which :class:`WorkerLost` says in one line (docs/cluster.md).

Results come back in submission order on every backend (``return_as="list"``).
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
import time
from typing import Any, Sequence

from evo.errors import ConfigError, EvoError
from evo.schema import Interval, OneOf, check_fields
from evo.estimator.registry import estimate
from evo.fitness.fitness import AGGREGATE, FitnessResult, Objective, ScenarioSums, scenario_sums, score
from evo.fitness.scenario import Scenario
from evo.search.racing import Racing, race

BACKENDS: tuple[str, ...] = ("loky", "multiprocessing", "threading", "dask")
EVALUATOR_CONSTRAINTS = {"aggregate": AGGREGATE, "backend": OneOf(BACKENDS),
                         "n_jobs": Interval(1, 4096, integer=True)}

class WorkerLost(EvoError):
    """A dask task whose workers kept dying (the scheduler gave up on it); the run stops at
    its last checkpoint, from which ``evo evolve --resume`` continues."""


#: Per-process scenario cache: (spec.key(), label) -> Scenario.
_SCENARIOS: dict[tuple[str, str], Scenario] = {}


#: Scenarios a process keeps: a run with --refresh meets new ones every few generations, and
#: the oldest go first (a dict keeps insertion order).
CACHE_SIZE = 256


def cached_scenarios(specs: Sequence[Any]) -> list[Scenario]:
    """The simulated scenarios of ``specs``, from this process's cache."""
    out = []
    for spec in specs:
        k = (spec.key(), spec.label)
        sc = _SCENARIOS.get(k)
        if sc is None:
            while len(_SCENARIOS) >= CACHE_SIZE:
                del _SCENARIOS[next(iter(_SCENARIOS))]
            sc = _SCENARIOS[k] = spec.simulate()
        out.append(sc)
    return out


_WATCHING = False


def watch_parent(interval: float = 1.0) -> None:
    """In a worker process: exit when the process that started it is gone (a parent killed
    with SIGKILL cannot stop its workers; they would otherwise run on, orphaned, until their
    idle timeout). A daemon thread compares ``os.getppid()`` with the first one it saw."""
    global _WATCHING
    if _WATCHING:
        return
    _WATCHING = True
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(interval)
        os._exit(1)

    threading.Thread(target=watch, name="evo-parent-watch", daemon=True).start()


def evaluate_one(config: Any, specs: tuple[Any, ...], objective: Objective,
                 aggregate: str, in_worker: bool = False) -> FitnessResult:
    """What a worker runs: the score of one config over the (cached) scenarios of ``specs``."""
    if in_worker:
        watch_parent()
    return score(config, cached_scenarios(specs), objective, aggregate)


def sums_one(config: Any, specs: tuple[Any, ...], aligned: bool, in_worker: bool = False) -> list[ScenarioSums]:
    """What a worker runs for racing: one config's sums over some (cached) scenarios."""
    if in_worker:
        watch_parent()
    return [scenario_sums(sc, estimate(config, sc), aligned) for sc in cached_scenarios(specs)]


def code_digest() -> str:
    """A digest of this process's evo sources (every ``.py`` under the package, by relative
    path) with the Python, numpy and numba versions: what a worker on another machine must
    share with the parent for its results to be the parent's bits (docs/cluster.md)."""
    import hashlib
    import sys
    from pathlib import Path

    import numba
    import numpy

    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256(f"python {sys.version_info[:2]} numpy {numpy.__version__} numba {numba.__version__}\n".encode())
    for rel in sorted(p.relative_to(root).as_posix() for p in root.rglob("*.py")):
        h.update(rel.encode() + b"\0" + (root / rel).read_bytes() + b"\0")
    return h.hexdigest()[:16]


def check_workers(client: Any, expected: str) -> None:
    """Refuse a cluster any of whose workers runs other evo code than ``expected`` (its
    :func:`code_digest`), or cannot import evo at all; workers that join later are not seen."""
    try:
        digests = client.run(code_digest)
    except Exception as exc:  # a worker without evo cannot unpickle the function
        raise ConfigError(f"the dask workers cannot run evo ({type(exc).__name__}: {' '.join(str(exc).split())}); "
                          f"install the same evo on every worker machine (docs/cluster.md)") from None
    other = sorted(w for w, d in digests.items() if d != expected)
    if other:
        raise ConfigError(f"dask worker {other[0]}{f' (and {len(other) - 1} more)' if len(other) > 1 else ''} runs "
                          f"other evo code or numpy/numba versions (digest {digests[other[0]]}, here {expected}); "
                          f"install the same evo on every worker machine (docs/cluster.md)")


def check_scheduler(backend: str, scheduler: str | None) -> None:
    """A scheduler address goes with the dask backend only (one error otherwise)."""
    if scheduler and backend != "dask":
        raise ConfigError(f"--scheduler needs --backend dask (scheduler {scheduler!r}, backend {backend!r})")


class Evaluator:
    """Scores configurations over fixed scenarios, in parallel; use as a context manager.

    Args:
        specs: scenario specs (hashable, with ``key()``, ``simulate()``, ``label``, ``group``).
        objective: the objective (or its name).
        aggregate: "mean", "worst" or "pooled" over scenario groups.
        n_jobs: worker processes (1: in this process).
        backend: one of :data:`BACKENDS`.
        scheduler: a dask scheduler address (dask only); None starts a LocalCluster.
    """

    def __init__(self, specs: Sequence[Any], objective: Objective | str = Objective(), aggregate: str = "mean",
                 n_jobs: int = 1, backend: str = "loky", scheduler: str | None = None) -> None:
        if not specs:
            raise ConfigError("an evaluator needs at least one scenario")
        check_fields({"aggregate": aggregate, "backend": backend, "n_jobs": n_jobs}, EVALUATOR_CONSTRAINTS)
        check_scheduler(backend, scheduler)
        self.specs = tuple(specs)
        self.objective = Objective.parse(objective) if isinstance(objective, str) else objective
        self.aggregate = aggregate
        self.n_jobs, self.backend, self.scheduler = n_jobs, backend, scheduler
        self._stack: contextlib.ExitStack | None = None
        self._parallel = None
        self.client = None

    @property
    def in_process(self) -> bool:
        return self.n_jobs == 1 and self.backend != "dask"

    def __enter__(self) -> "Evaluator":
        from joblib import Parallel

        stack = contextlib.ExitStack()
        try:
            if self.backend == "dask":
                try:
                    from distributed import Client, LocalCluster
                except ImportError:  # pragma: no cover - dask is a declared extra
                    raise ConfigError("--backend dask needs dask[distributed] (pip install 'evo[dask]')") from None
                if self.scheduler:
                    try:
                        self.client = stack.enter_context(Client(self.scheduler, timeout="20s"))
                    except OSError as exc:
                        raise ConfigError(f"cannot reach the dask scheduler at {self.scheduler} ({exc})") from None
                    check_workers(self.client, code_digest())
                else:
                    cluster = stack.enter_context(LocalCluster(n_workers=self.n_jobs, threads_per_worker=1,
                                                               processes=True, dashboard_address=None))
                    self.client = stack.enter_context(Client(cluster))
            elif not self.in_process:
                # batch_size=1: evaluations differ in cost by several times, and joblib's
                # automatic batching would leave one worker idle at the end of a generation.
                self._parallel = stack.enter_context(Parallel(n_jobs=self.n_jobs, backend=self.backend,
                                                              return_as="list", batch_size=1))
        except BaseException:
            stack.close()
            raise
        self._stack = stack
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._stack is not None:
            self._stack.close()
        self._stack, self._parallel, self.client = None, None, None

    def _run(self, fn: Any, calls: Sequence[tuple[Any, ...]]) -> list[Any]:
        """``fn(*args)`` for each call, in order: here, or on the workers."""
        if self.in_process:
            return [fn(*args) for args in calls]
        if self.client is not None:
            return self._run_dask(fn, calls)
        if self._parallel is None:
            raise RuntimeError("use the Evaluator as a context manager ('with Evaluator(...) as ev:')")
        from joblib import delayed

        # loky and multiprocessing workers are this process's children: they watch it.
        in_worker = self.backend in ("loky", "multiprocessing")
        return self._parallel(delayed(fn)(*args, in_worker) for args in calls)

    def _run_dask(self, fn: Any, calls: Sequence[tuple[Any, ...]]) -> list[Any]:
        """``fn(*args)`` for each call as one dask future each, gathered in order."""
        from distributed import KilledWorker

        if not calls:
            return []
        columns = [list(c) for c in zip(*calls)]
        # dask workers are not this process's children (in_worker=False: nothing to watch).
        futures = self.client.map(fn, *columns, [False] * len(calls), pure=False)
        try:
            return self.client.gather(futures)
        except KilledWorker as exc:
            raise WorkerLost(f"the dask cluster gave up on an evaluation: the workers running it died "
                             f"({' '.join(str(exc).split())}); the run stopped at its last checkpoint "
                             f"(evo evolve --resume FOLDER continues it, docs/cluster.md)") from None
        finally:
            self.client.cancel(futures)

    def evaluate(self, configs: Sequence[Any]) -> list[FitnessResult]:
        """The results of ``configs``, in their order."""
        return self._run(evaluate_one, [(c, self.specs, self.objective, self.aggregate) for c in configs])

    def evaluate_on(self, configs: Sequence[Any], specs: Sequence[Any],
                    objective: Objective | None = None) -> list[FitnessResult]:
        """The results of ``configs`` over other scenarios (a validation or held-out set) with
        this evaluator's aggregate and workers (no second pool) and its objective, or
        ``objective``."""
        if not specs:
            raise ConfigError("an evaluation needs at least one scenario")
        specs = tuple(specs)
        objective = self.objective if objective is None else objective
        return self._run(evaluate_one, [(c, specs, objective, self.aggregate) for c in configs])

    def score_tasks(self, configs: Sequence[Any], specs: Sequence[Any] | None = None) -> Any:
        """A racing scorer (:data:`evo.search.racing.ScoreTasks`) of ``configs``: each task
        (candidate, spec indices) gives that config's sums on those scenarios (of ``specs``,
        default this evaluator's)."""
        aligned = self.objective.aligned
        specs = self.specs if specs is None else tuple(specs)

        def run(tasks: list[tuple[int, list[int]]]) -> list[list[ScenarioSums]]:
            return self._run(sums_one, [(configs[i], tuple(specs[k] for k in ks), aligned) for i, ks in tasks])
        return run

    def race(self, configs: Sequence[Any], specs: Sequence[Any], racing: Racing, bar: float = math.inf,
             objective: Objective | None = None) -> list[FitnessResult]:
        """The results of ``configs`` over ``specs`` raced a rung at a time under ``racing``
        (:func:`evo.search.racing.race`), with this evaluator's aggregate and workers and its
        objective, or ``objective``; ``bar``: the bound rule's threshold."""
        specs = tuple(specs)
        return race(len(configs), [s.label for s in specs], [s.group for s in specs], self.spec_frames(specs),
                    self.score_tasks(configs, specs), self.objective if objective is None else objective,
                    self.aggregate, racing, bar)

    def spec_frames(self, specs: Sequence[Any] | None = None) -> list[int]:
        """Each scenario's number of frames (simulated here, once: milliseconds each)."""
        return [len(sc) for sc in cached_scenarios(self.specs if specs is None else specs)]

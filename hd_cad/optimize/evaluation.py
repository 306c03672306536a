"""Fanning population evaluations out: in this process, over worker processes, or over Dask.

An evaluator maps a population X of shape (P, 6) to a :class:`FastEvaluation`. The objective
object is sent to each worker once; each worker evaluates a contiguous chunk of rows.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from dataclasses import fields

import numpy as np

from hd_cad.errors import HdCadError, OptionError
from hd_cad.model.objective import FastEvaluation, FastObjective

_WORKER_OBJECTIVE: FastObjective | None = None


def _init_worker(objective: FastObjective) -> None:
    global _WORKER_OBJECTIVE
    _WORKER_OBJECTIVE = objective


def _eval_in_worker(args):
    X, with_dual_gap = args
    return _WORKER_OBJECTIVE.evaluate(X, with_dual_gap)


def _eval_chunk(objective: FastObjective, X: np.ndarray, with_dual_gap: bool) -> FastEvaluation:
    return objective.evaluate(X, with_dual_gap)


def _concat(parts: list[FastEvaluation]) -> FastEvaluation:
    return FastEvaluation(**{f.name: np.concatenate([getattr(p, f.name) for p in parts])
                             for f in fields(FastEvaluation)})


class Evaluator:
    """Evaluate populations with ``objective``, serially, on ``workers`` processes, or on Dask.

    Use as a context manager so that pools and clients are closed. ``nfev`` counts designs.
    """

    def __init__(self, objective: FastObjective, workers: int = 1,
                 dask_address: str | None = None, dask_timeout_s: float = 10.0):
        cores = os.cpu_count() or 1
        if not 1 <= workers <= cores:
            raise OptionError(f"workers = {workers}: must be between 1 and this machine's "
                              f"{cores} cores")
        self.objective = objective
        self.workers = workers
        self.dask_address = dask_address
        self.dask_timeout_s = dask_timeout_s
        self.nfev = 0
        self._pool = None
        self._client = None
        self._remote_objective = None

    def __enter__(self) -> "Evaluator":
        if self.dask_address:
            try:
                from distributed import Client
            except ImportError as err:  # pragma: no cover - depends on the environment
                raise HdCadError("--dask needs the 'distributed' package: "
                                 "pip install 'hd-cad[dask]'") from err
            try:
                self._client = Client(self.dask_address, timeout=f"{self.dask_timeout_s}s")
            except Exception as err:           # refused, timed out, or a malformed address
                raise HdCadError(f"cannot reach the Dask scheduler at {self.dask_address!r}: "
                                 f"{err}") from err
            self._remote_objective = self._client.scatter(self.objective, broadcast=True)
        elif self.workers > 1:
            ctx = mp.get_context("spawn")
            self._pool = ctx.Pool(self.workers, initializer=_init_worker,
                                  initargs=(self.objective,))
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool = None
        if self._client is not None:
            self._client.close()
            self._client = None

    def _n_chunks(self) -> int:
        if self._client is not None:
            return max(1, sum(self._client.nthreads().values()))
        return self.workers if self._pool is not None else 1

    def __call__(self, X: np.ndarray, with_dual_gap: bool = False) -> FastEvaluation:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        self.nfev += X.shape[0]
        chunks = [c for c in np.array_split(X, min(self._n_chunks(), X.shape[0])) if len(c)]
        if self._client is not None:
            futures = self._client.map(_eval_chunk, [self._remote_objective] * len(chunks),
                                       chunks, [with_dual_gap] * len(chunks), pure=False)
            return _concat(self._client.gather(futures))
        if self._pool is not None and len(chunks) > 1:
            return _concat(self._pool.map(_eval_in_worker, [(c, with_dual_gap) for c in chunks]))
        return self.objective.evaluate(X, with_dual_gap)

"""Niches: one CMA-ES per value of the space's structural choice genes (thesis: "Finding
optimal algorithm settings"; SPEC §6; docs/search.md "Niches"; issue 12 item 2).

Why: the search stalls in one discrete basin (docs/search.md "Why the GA stalls"). The
stateless climber scores better than the stateful one while the continuous genes are still
untuned, so every method that shares one population or one mean across ``climber.stateless``
drifts there early; the stateful climber is better once its continuous genes are tuned for
it, but a child that flips the gene alone is discarded. Held apart, evo's ``cma`` with
``stateless = false`` reached 0.306-0.335 m at 240 evaluations on medium (4 seeds), where
no method sharing the gene averaged below 0.35.

How: the niche genes are the space's :attr:`~evo.search.genes.GeneSpace.niche` (for the
climber: ``climber.stateless``). Each combination of their values is a niche, searched by
its own :class:`~evo.search.cma.CmaEs` over the other genes, with the niche genes fixed.
Each ``ask`` is one generation of one niche, chosen by a pure function of what was told:

1. **warm-up**: every niche gets ``warmup`` generations, in turn;
2. **leader**: the niche with the lowest best at **equal effort** (each niche's best after as
   many evaluations as the least-tried niche has had) gets the next generation, unless the
   others together have had less than ``share`` of all evaluations, in which case the
   least-tried other niche does. Comparing at equal effort lets a niche that starts worse
   but improves faster take the lead once the others' share has shown it.

No budget is needed (the rule is anytime). A space without niche genes has one niche, and
the strategy is then ``cma`` (asked in the same order, with a seed drawn from this
strategy's generator).

Randomness: each niche's CMA-ES has its own generator, seeded at setup from this strategy's
one generator; their whole states (JSON data, :meth:`Strategy.state_dict`) are part of this
one's, so a resumed run continues bit for bit. Hand-set seeds go to the niche of their niche
genes' values.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from evo.schema import Interval
from evo.search.base import Param, Strategy
from evo.search.cma import CmaEs
from evo.search.genes import GeneSpace


class NicheSearch(Strategy):
    """A CMA-ES per niche with leader-plus-share allocation (see the module docstring)."""

    name = "niche"
    summary = ("one CMA-ES per value of the space's structural choice genes (climber.stateless), "
               "generations to the leader at equal effort")
    parameters = (
        Param("share", 0.25, Interval(0.0, 1.0, hi_open=True),
              "least fraction of evaluations the niches behind the leader get together"),
        Param("warmup", 2, Interval(1, 100_000, integer=True), "generations every niche gets first"),
        Param("population", None, Interval(2, 100_000, integer=True),
              "samples per generation of each niche's CMA-ES (default: 4 + 3 ln genes)"),
        Param("sigma0", 0.2, Interval(0.0, 1.0, lo_open=True), "initial step size of each niche's CMA-ES"),
    )

    def _derived_params(self, params: dict[str, Any]) -> dict[str, Any]:
        return {"share": float(params["share"]), "sigma0": float(params["sigma0"])}

    def _setup(self) -> None:
        space = self.space
        self.fixed = np.array([space.index(n) for n in space.niche], dtype=int)
        self.free = np.setdiff1d(np.arange(space.dim), self.fixed)
        sub = GeneSpace(tuple(space.genes[i] for i in self.free))
        #: each niche's values of the niche genes (choice indices), in order
        self.values = [np.array(v, dtype=float) for v in
                       itertools.product(*(range(space.genes[i].n_choices) for i in self.fixed))]
        inner = {"sigma0": self.sigma0}
        if self.population is not None:
            inner["population"] = self.population
        seeds = self.rng.integers(0, 2**63 - 1, size=len(self.values))
        self.niches = [CmaEs(sub, seed=int(s), hall_of_fame=1, seeds=self._seeds_of(v), **inner)
                       for s, v in zip(seeds, self.values)]
        #: per niche: (evaluations so far, best so far) after each of its generations
        self.curves: list[list[tuple[int, float]]] = [[] for _ in self.niches]

    @property
    def evals(self) -> list[int]:
        """Evaluations each niche has had."""
        return [c[-1][0] if c else 0 for c in self.curves]

    def _seeds_of(self, values: np.ndarray) -> np.ndarray:
        if not len(self.seeds):
            return np.zeros((0, len(self.free)))
        mine = np.all(self.seeds[:, self.fixed] == values, axis=1)
        return self.seeds[mine][:, self.free]

    # allocation ---------------------------------------------------------------------------

    def best_at(self, k: int, effort: int) -> float:
        """Niche ``k``'s best score after at most ``effort`` evaluations (inf before any)."""
        best = math.inf
        for n, b in self.curves[k]:
            if n > effort:
                break
            best = b
        return best

    def next_niche(self) -> int:
        """The niche the next generation goes to: a pure function of what was told, so the
        same between an ``ask`` and its ``tell``."""
        gens = [len(c) for c in self.curves]
        if min(gens) < self.warmup:
            return int(np.argmin(gens))          # warm-up in turn (lowest index first on ties)
        evals = self.evals
        effort = min(evals)
        leader = min(range(len(self.niches)), key=lambda k: (self.best_at(k, effort), k))
        others = [k for k in range(len(self.niches)) if k != leader]
        if others and sum(evals[k] for k in others) < self.share * sum(evals):
            return min(others, key=lambda k: (evals[k], k))
        return leader

    # the strategy -------------------------------------------------------------------------

    def _batch_size(self) -> int:
        return self.niches[self.next_niche()].batch_size

    def _internal_ask(self, n: int) -> np.ndarray:
        k = self.next_niche()
        sub = np.array(self.niches[k].ask(n))
        out = np.empty((n, self.space.dim))
        out[:, self.free] = sub
        out[:, self.fixed] = self.values[k]
        return out

    def _internal_tell(self, genomes: np.ndarray, scores: np.ndarray) -> None:
        k = self.next_niche()                     # the niche asked: nothing was told since
        self.niches[k].tell(list(genomes[:, self.free]), list(scores))
        n, prev = self.curves[k][-1] if self.curves[k] else (0, math.inf)
        self.curves[k].append((n + len(scores), min(prev, float(np.min(scores)))))

    def _internal_state(self) -> dict[str, Any]:
        return {"niches": [s.state_dict() for s in self.niches],
                "curves": [[[n, b] for n, b in c] for c in self.curves]}

    def _load_internal_state(self, state: dict[str, Any]) -> None:
        # Checkpoints written before this also hold "evals" and "asked": both follow from "curves".
        for s, st in zip(self.niches, state["niches"]):
            s.load_state_dict(st)
        self.curves = [[(int(n), float(b)) for n, b in c] for c in state["curves"]]

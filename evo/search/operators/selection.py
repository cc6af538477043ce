"""Parent selection (docs/search.md "Operators"): k-way tournament.

Lower scores are better. A tournament draws ``k`` contestants with replacement and keeps
the best; ties go to the lower index (the population is kept sorted best first, so that is
also the better-ranked one).
"""

from __future__ import annotations

import numpy as np


def tournament(scores: np.ndarray, n: int, k: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``n`` winners of ``k``-way tournaments over ``scores``.

    Args:
        scores: one score per individual, lower is better.
        n: how many winners.
        k: contestants per tournament (1 is uniform random selection).
        rng: the strategy's generator.
    """
    scores = np.asarray(scores, dtype=float)
    if k < 1:
        raise ValueError(f"tournament size must be >= 1, got {k}")
    contestants = rng.integers(0, len(scores), size=(n, k))
    # lexsort: by score, then by index, so ties are broken deterministically.
    order = np.lexsort((contestants, scores[contestants]), axis=1)
    return contestants[np.arange(n), order[:, 0]]

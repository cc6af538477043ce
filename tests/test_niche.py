"""The niche strategy (evo/search/niche.py; issue 12 item 2): each generation holds one niche,
the allocation rule (warm-up, leader at equal effort, the others' share), hand-set seeds go to
their niche, it escapes a deceptive basin that a shared CMA-ES falls into, and a raced
``evo evolve --strategy niche`` run resumes byte-identically after SIGKILL. The ask/tell
contract, determinism and the state round trip are the shared tests of
tests/test_search_strategies.py, which every registered strategy passes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from evo.errors import ConfigError
from evo.estimator.climber.space import ClimberSpace
from evo.estimator.climber.handset import HANDSET
from evo.search.cma import CmaEs
from evo.search.genes import Gene, GeneSpace
from evo.search.niche import NicheSearch
from test_racing import assert_resumes_byte_identically  # tests/ is on the path (conftest)

CODEC = ClimberSpace(halvings=(4, 16))
SPACE = CODEC.genes
FLAG = SPACE.index("climber.stateless")


def test_the_climber_space_names_stateless_as_its_niche_gene_and_bad_niches_are_refused():
    assert SPACE.niche == ("climber.stateless",)
    assert ClimberSpace(stateless=False).genes.niche == ()
    genes = (Gene("a", "real"), Gene("b", "choice", choices=(False, True)))
    with pytest.raises(ConfigError, match="niche gene 'a' is not a choice gene"):
        GeneSpace(genes, niche=("a",))
    with pytest.raises(ConfigError, match="niche gene 'c' is not a choice gene"):
        GeneSpace(genes, niche=("c",))


def _drive(s: NicheSearch, objective, generations: int) -> list[int]:
    """The niche (its stateless value) of each generation."""
    out = []
    for _ in range(generations):
        g = np.array(s.ask())
        assert len(set(g[:, FLAG])) == 1, "a generation holds one niche"
        out.append(int(g[0, FLAG]))
        s.tell(list(g), [objective(x) for x in g])
    return out


def test_warm_up_in_turn_then_the_leader_with_the_others_share():
    # stateless = true is better everywhere: after the warm-up it leads, and false gets its share.
    s = NicheSearch(SPACE, seed=1, warmup=2, share=0.25)
    niches = _drive(s, lambda g: 1.0 - 0.5 * g[FLAG] + 1e-3 * float(np.sum(SPACE.to_unit(g))), 24)
    assert niches[:4] == [0, 1, 0, 1]
    assert niches[4:].count(1) > niches[4:].count(0) > 0
    false_share = s.evals[0] / sum(s.evals)
    assert 0.25 - 0.1 <= false_share <= 0.25 + 0.1


def test_the_leader_is_compared_at_equal_effort():
    s = NicheSearch(SPACE, seed=0, warmup=1, share=0.2)
    # niche 0 has had 10 evaluations (best 0.5), niche 1 has had 40: 0.9 at 10, then 0.1.
    s.curves = [[(10, 0.5)], [(10, 0.9), (20, 0.8), (30, 0.2), (40, 0.1)]]
    assert s.evals == [10, 40]
    assert s.best_at(1, 10) == 0.9 and s.best_at(1, 35) == 0.2 and math.isinf(s.best_at(0, 5))
    assert s.next_niche() == 0          # at 10 evaluations each, niche 0 is ahead
    s.curves[1][0] = (10, 0.4)
    assert s.next_niche() == 1          # now niche 1 is ahead at equal effort ...
    s.curves[0] = [(5, 0.5)]
    s.curves[1] = [(5, 0.4), (40, 0.1)]
    assert s.next_niche() == 0          # ... but niche 0 has had less than its share (5 < 0.2 * 45)


def test_hand_set_seeds_go_to_the_niche_of_their_values():
    seeds = [CODEC.encode(c) for c, _ in HANDSET.values()]
    s = NicheSearch(SPACE, seed=0, seeds=seeds)
    for k, niche in enumerate(s.niches):
        mine = [g for g in seeds if g[FLAG] == s.values[k][0]]
        assert len(niche.seeds) == len(mine)
        for a, b in zip(niche.seeds, mine):
            assert np.array_equal(a, np.delete(b, FLAG))


def test_a_space_without_niche_genes_is_one_cma_es_with_a_derived_seed():
    space = ClimberSpace(stateless=False).genes
    s = NicheSearch(space, seed=3)
    seed = int(np.random.default_rng(3).integers(0, 2**63 - 1, size=1)[0])
    ref = CmaEs(space, seed=seed)
    for _ in range(3):
        a, b = np.array(s.ask()), np.array(ref.ask())
        assert np.array_equal(a, b)
        scores = [float(np.sum(space.to_unit(g) ** 2)) for g in a]
        s.tell(list(a), scores)
        ref.tell(list(b), scores)


def test_it_escapes_the_basin_a_shared_cma_es_falls_into():
    """Deceptive, like the climber's: stateless = true is good at once (0.5 plus a little,
    least at one point), stateless = false is bad until its other genes are tuned towards
    another point, then best (down to 0); the other genes do not transfer between the two."""
    rng = np.random.default_rng(5)
    good, decoy = rng.random(SPACE.dim), rng.random(SPACE.dim)
    others = np.arange(SPACE.dim) != FLAG

    def objective(g: np.ndarray) -> float:
        u = SPACE.to_unit(g)[others]
        if g[FLAG] == 1:
            return 0.5 + 0.01 * float(np.sum((u - decoy[others]) ** 2))
        return float(np.sum((u - good[others]) ** 2))

    budget = 3000
    for seed in (0, 1):
        niche, cma = NicheSearch(SPACE, seed=seed), CmaEs(SPACE, seed=seed)
        for s in (niche, cma):
            while s.evaluations < budget:
                g = s.ask()
                s.tell(g, [objective(x) for x in g])
        assert niche.best.score < 0.1 and niche.best.genome[FLAG] == 0
        assert cma.best.score > 0.5 and cma.best.genome[FLAG] == 1


def _evolve(runs, name: str) -> list[str]:
    return ["evolve", "--name", name, "--strategy", "niche", "--warmup", "1", "--population", "4",
            "--regime", "all", "--generations", "4", "--seed", "4", "--scenarios-count", "2",
            "--scenario-duration", "2", "--runs-dir", str(runs), "--quiet", "--n-jobs", "1"]


def test_a_raced_niche_run_killed_mid_run_resumes_byte_identically(tmp_path):
    assert_resumes_byte_identically(tmp_path, _evolve, "n", "after-checkpoint")

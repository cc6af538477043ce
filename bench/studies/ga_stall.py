"""Why the GA stalls (issue 12 item 2; docs/search.md "Search power"): which genes its
population fixes early, and its diversity over generations.

Runs evo's GA (defaults, no hand-set seeds) on the benchmark fitness of ``bench/peers.py``
(``scenario_set("train", regime, count, duration)``, default climber space) for each seed,
and after every generation looks at the population (``ga.pop``, the ``population`` best):

- diversity: the mean over genes of the population's standard deviation in unit
  coordinates (uniform random: about 0.29);
- fixed genes: a numeric gene whose unit standard deviation is below ``--tol``, or a choice
  gene on which the whole population agrees; for each on/off gene, the generation from which
  it stays fixed and at which value.

``--flip GENES``: each seed's best genome is scored again with each named choice gene
changed (does the stall hinge on one discrete gene?).

The same seed gives the same run as ``bench/peers.py``'s ``ga`` row (the printed best can be
checked against its results.csv).

    python bench/studies/ga_stall.py --regime medium --budget 480 --seeds 0,1,2 --flip climber.stateless,dynamic.on
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from tabulate import tabulate

from evo.estimator.climber.space import ClimberSpace
from evo.fitness.scenarios import scenario_set
from evo.search.ga import GeneticAlgorithm
from evo.search.parallel import Evaluator


def population_stats(space, pop: np.ndarray, tol: float) -> tuple[float, np.ndarray]:
    """(mean unit std over genes, mask of fixed genes) of a population (P, dim) of genomes."""
    u = space.to_unit(pop)
    std = u.std(axis=0)
    fixed = np.where(space.categorical, np.all(pop == pop[0], axis=0), std < tol)
    return float(std.mean()), fixed


def flipped(space: ClimberSpace, ev: Evaluator, genome: np.ndarray, names: list[str]) -> dict[str, float]:
    """The score of ``genome`` with each named choice gene moved to each other choice."""
    out = {}
    for n in names:
        i = space.genes.index(n)
        for c in range(space.genes.genes[i].n_choices):
            if c != genome[i]:
                x = genome.copy()
                x[i] = c
                out[f"{n}={space.genes.genes[i].choices[c]}"] = x
    return dict(zip(out, (r.score for r in ev.evaluate([space.decode(x) for x in out.values()]))))


def run_seed(space: ClimberSpace, ev: Evaluator, seed: int, budget: int, tol: float,
             flips: tuple[str, ...] = ()) -> dict:
    ga = GeneticAlgorithm(space.genes, seed=seed, key=space.key)
    genes = space.genes
    rows, fixed_since = [], {}
    best_at_gen = []
    while ga.evaluations < budget:
        g = ga.ask(min(ga.batch_size, budget - ga.evaluations))
        ga.tell(g, [r.score for r in ev.evaluate([space.decode(x) for x in g])])
        div, fixed = population_stats(genes, ga.pop, tol)
        for i in range(genes.dim):
            if fixed[i]:
                fixed_since.setdefault(i, ga.generation)
            else:
                fixed_since.pop(i, None)
        best_at_gen.append(ga.best.score)
        rows.append((ga.generation, ga.evaluations, ga.best.score, div, int(fixed.sum())))
    on_genes = [i for i, n in enumerate(genes.names) if n.endswith(".on") or n in ("climber.stateless",
                                                                                    "dynamic.alignment")]
    onoff = {genes.names[i]: (genes.genes[i].choices[int(ga.pop[0][i])], fixed_since.get(i)) for i in on_genes}
    return {"rows": rows, "onoff": onoff, "best": ga.best.score,
            "flips": flipped(space, ev, np.array(ga.best.genome), list(flips)),
            "fixed_numeric": sum(1 for i in fixed_since if not genes.genes[i].categorical)}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--regime", default="medium")
    p.add_argument("--count", type=int, default=2)
    p.add_argument("--duration", type=float, default=20.0)
    p.add_argument("--budget", type=int, default=480)
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--tol", type=float, default=0.02, help="unit std below which a numeric gene counts as fixed")
    p.add_argument("--n-jobs", type=int, default=2)
    p.add_argument("--flip", default="", help="choice genes to flip in each seed's best, e.g. climber.stateless")
    args = p.parse_args()
    flips = tuple(n for n in args.flip.split(",") if n)
    space = ClimberSpace()
    specs = scenario_set("train", args.regime, count=args.count, duration=args.duration)
    results = {}
    with Evaluator(specs, n_jobs=args.n_jobs) as ev:
        for seed in (int(s) for s in args.seeds.split(",")):
            results[seed] = r = run_seed(space, ev, seed, args.budget, args.tol, flips)
            print(f"seed {seed}: best {r['best']:.4f}", file=sys.stderr, flush=True)
    gens = sorted({row[0] for r in results.values() for row in r["rows"]})
    pick = [g for g in gens if g in (1, 2, 3, 5, 8, 10, 12, 15) or g == gens[-1]]
    table = []
    for g in pick:
        line = [g]
        for r in results.values():
            row = next(x for x in r["rows"] if x[0] == g)
            line.append(f"{row[2]:.4f} / {row[3]:.3f} / {row[4]}")
        table.append(line)
    print(f"per generation: best / diversity (mean unit std) / fixed genes (of {space.genes.dim}); "
          f"{args.regime}, {args.count} x {args.duration:g} s, budget {args.budget}")
    print(tabulate(table, headers=["gen", *(f"seed {s}" for s in results)], tablefmt="github"))
    names = list(next(iter(results.values()))["onoff"])
    print("\nfinal population's best: on/off genes (value, generation from which the whole population holds it)")
    print(tabulate([[n, *(f"{r['onoff'][n][0]} @ {r['onoff'][n][1]}" for r in results.values())] for n in names]
                   + [["best", *(f"{r['best']:.4f}" for r in results.values())]],
                   headers=["gene", *(f"seed {s}" for s in results)], tablefmt="github"))
    if flips:
        keys = sorted({k for r in results.values() for k in r["flips"]})
        print("\nthe best genome with one choice gene changed (score)")
        print(tabulate([[k, *(f"{r['flips'][k]:.4f}" if k in r["flips"] else "(its value)" for r in results.values())]
                        for k in keys], headers=["change", *(f"seed {s}" for s in results)], tablefmt="github"))
    return 0


if __name__ == "__main__":
    sys.exit(main())

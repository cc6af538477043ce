"""Why the slow-evolved config loses to static_smooth on heldout/slow: score the slow,
slow-noisy, medium and all runs and static_smooth on a larger held-out slow set (24
scenarios) and on fresh motions with the training noise. Run: python runs/why_slow.py"""
from dataclasses import replace
from evo.estimator import load_config
from evo.fitness import Fitness, scenario_set
from evo.fitness.scenarios import TRAIN_NOISE
cfgs = {n: load_config(f"runs/{n}/best_export.toml") for n in ("slow", "slow-noisy", "medium", "all")}
cfgs["static_smooth"] = load_config("runs/handset/static_smooth.toml")
big = scenario_set("heldout", "slow", count=8)                       # 24 held-out scenarios
fresh = [replace(s, seed=s.seed + 50, noise=TRAIN_NOISE, jitter=0.0, geometry=scenario_set("train", "slow")[0].geometry,
                 name=s.name + "-trainnoise") for s in big if "nominal" in s.name]   # new motions, training noise
for label, specs in (("heldout/slow x24", big), ("fresh motions, train noise x8", fresh)):
    f = Fitness(specs)
    print(label, {n: round(f(c), 4) for n, c in cfgs.items()})

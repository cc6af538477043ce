"""Simulator, scenarios, metrics and the fitness function (thesis: "Offline experiment",
"Finding optimal algorithm settings"; SPEC §3–4, §6)."""

from evo.fitness.fitness import AGGREGATES, Fitness, FitnessResult, Objective, score, score_estimates
from evo.fitness.frames import Frames, read_frames, write_frames
from evo.fitness.metrics import QUANTITIES, ErrorSums, metrics_table, wrap_angle
from evo.fitness.scenario import REGIMES, NoiseSpec, Scenario, ScenarioSpec, simulate
from evo.fitness.scenarios import SETS, scenario_set

__all__ = [
    "AGGREGATES", "Fitness", "FitnessResult", "Objective", "score", "score_estimates", "Frames",
    "read_frames", "write_frames", "QUANTITIES", "ErrorSums", "metrics_table", "wrap_angle",
    "REGIMES", "NoiseSpec", "Scenario", "ScenarioSpec", "simulate", "SETS", "scenario_set",
]

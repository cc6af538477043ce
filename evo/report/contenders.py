"""What ``evo compare`` puts side by side (thesis: "Experimental results"; SPEC §5-6):
configuration files, run folders of ``evo evolve``, the hand-set configurations and the two
baselines.

A run folder is a folder with a ``best.toml`` (the best configuration of the run); it is
named by the folder, and its ``settings.toml`` says which regime it was evolved for and its
``history.csv`` gives the fitness-over-generations figure. Anything that is neither a
``.toml`` file nor such a folder is refused with one error naming it.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

from evo.errors import ConfigError
from evo.estimator.config import EstimatorConfig, load_config
from evo.estimator.estimator import BASELINES
from evo.handset import HANDSET

KINDS: tuple[str, ...] = ("baseline", "handset", "evolved", "config")
#: The configuration every evolved run is compared with for S1, unless its settings name another.
DEFAULT_START = "thesis_initial"


@dataclass(frozen=True, eq=False)
class Contender:
    """One thing to score.

    Attributes:
        name: its label in tables and figures (a run's folder name, a file's stem, a baseline's name).
        kind: "baseline", "handset", "evolved" (a run folder) or "config" (a TOML file).
        config: the estimator configuration (None for a baseline).
        baseline: the baseline name ("zeros" or "gravity") or None.
        source: where it came from (a path, or "evo.handset").
        evolved_for: the regime a run was evolved for (runs only; None when unknown).
        evolved_from: the configuration a run started from (runs only), for S1.
        objective: the objective a run was evolved on (runs only; None when unknown).
        trained_on: the scenario set a run trained on (runs only; None when unknown).
        history: the run's history.csv, if it has one.
    """

    name: str
    kind: str
    config: EstimatorConfig | None = None
    baseline: str | None = None
    source: str = ""
    evolved_for: str | None = None
    evolved_from: str | None = None
    objective: str | None = None
    trained_on: str | None = None
    history: Path | None = None

    @property
    def target(self) -> EstimatorConfig | str:
        """What a worker runs: a config, or a baseline's name."""
        return self.config if self.config is not None else self.baseline  # type: ignore[return-value]


def _find_key(data: dict[str, Any], key: str) -> Any:
    """``key`` at the top of a settings file or in one of its tables (the layout is the search's)."""
    if key in data:
        return data[key]
    for value in data.values():
        if isinstance(value, dict) and key in value:
            return value[key]
    return None


def _objective_name(value: Any) -> str | None:
    """"positions_mae", or {quantity = "positions", statistic = "mae"}, as a name."""
    if isinstance(value, str):
        return value
    if isinstance(value, dict) and "quantity" in value:
        return f"{value['quantity']}_{value.get('statistic', 'mae')}"
    return None


def read_settings(path: Path) -> dict[str, Any]:
    """A run's settings.toml as a dict ({} when the run has none)."""
    if not path.is_file():
        return {}
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None


def run_contender(folder: Path) -> Contender:
    """The contender of a run folder: its best.toml, named by the folder."""
    folder = Path(folder)
    best = folder / "best.toml"
    if not best.is_file():
        if (folder / "settings.toml").is_file():
            raise ConfigError(f"{folder}: the run has no best.toml yet (no generation has finished)")
        raise ConfigError(f"{folder}: not a run folder (it has no best.toml)")
    settings = read_settings(folder / "settings.toml")
    regime = _find_key(settings, "regime")
    start = _find_key(settings, "start")
    objective = _find_key(settings, "objective")
    trained_on = _find_key(settings, "scenario_set")
    # "start" may be a path to a TOML; the comparison knows configurations by name.
    start_name = Path(str(start)).stem if isinstance(start, str) and start else DEFAULT_START
    history = folder / "history.csv"
    return Contender(
        name=folder.resolve().name, kind="evolved", config=load_config(best), source=str(folder),
        evolved_for=str(regime) if isinstance(regime, str) else None, evolved_from=start_name,
        objective=_objective_name(objective),
        trained_on=str(trained_on) if isinstance(trained_on, str) else None,
        history=history if history.is_file() else None,
    )


def path_contender(text: str) -> Contender:
    """A contender from a command-line argument: a TOML config or a run folder."""
    path = Path(text)
    if path.is_dir():
        return run_contender(path)
    if path.is_file() and path.suffix == ".toml":
        return Contender(name=path.stem, kind="config", config=load_config(path), source=str(path))
    if not path.exists():
        raise ConfigError(f"{text}: no such file or folder (give a .toml config or a run folder)")
    raise ConfigError(f"{text}: neither a .toml config nor a run folder (a folder with best.toml)")


def handset_contenders(folder: Path | None) -> list[Contender]:
    """Every hand-set configuration: the files ``folder/*.toml`` when there are any, else
    :data:`evo.handset.HANDSET` (the same configurations, from code)."""
    files = sorted(Path(folder).glob("*.toml")) if folder is not None and Path(folder).is_dir() else []
    if files:
        # The order of evo.handset first (the thesis's order), then any other files by name.
        rank = {n: i for i, n in enumerate(HANDSET)}
        files.sort(key=lambda p: (rank.get(p.stem, len(rank)), p.stem))
        return [Contender(name=p.stem, kind="handset", config=load_config(p), source=str(p)) for p in files]
    return [Contender(name=n, kind="handset", config=c, source="evo.handset") for n, (c, _) in HANDSET.items()]


def baseline_contenders() -> list[Contender]:
    return [Contender(name=b, kind="baseline", baseline=b, source="baseline") for b in BASELINES]


def _unique(name: str, taken: set[str]) -> str:
    out, i = name, 2
    while out in taken:
        out, i = f"{name}_{i}", i + 1
    return out


def gather(paths: Sequence[str], handset_dir: Path | None = Path("runs/handset"),
           extra: Iterable[Contender] = ()) -> list[Contender]:
    """Baselines, hand-set configs, then the given paths (in order), with unique names.

    A given path that is one of the hand-set files is not added twice.
    """
    out = baseline_contenders() + handset_contenders(handset_dir)
    seen = {Path(c.source).resolve() for c in out if c.kind == "handset" and c.source != "evo.handset"}
    taken = {c.name for c in out}
    for c in [path_contender(p) for p in paths] + list(extra):
        if c.kind == "config" and Path(c.source).resolve() in seen:
            continue
        name = _unique(c.name, taken)
        taken.add(name)
        out.append(c if name == c.name else Contender(**{**c.__dict__, "name": name}))
    return out

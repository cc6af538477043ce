"""What ``evo compare`` puts side by side (thesis: "Experimental results"; SPEC §5-6):
configuration files, run folders of ``evo evolve``, the hand-set configurations and the two
baselines.

A run folder is a folder with a ``best.toml`` (the best configuration of the run) and a
``settings.toml``, read through :class:`~evo.search.folder.RunFolder`; it is named by the
folder, its settings say which regime it was evolved for and its ``history.csv`` gives the
fitness-over-generations figure. Anything that is neither a
``.toml`` file nor such a folder is refused with one error naming it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

from evo.errors import ConfigError
from evo.estimator.baselines import BASELINES, BaselineConfig
from evo.estimator.registry import load_config
from evo.estimator.climber.handset import HANDSET
from evo.presets import looks_like_name, presets
from evo.search.folder import RunFolder
from evo.search.verify import check_best_toml, verified_hall

KINDS: tuple[str, ...] = ("baseline", "handset", "evolved", "config")
#: The configuration every evolved run is compared with for S1, unless its settings name another.
DEFAULT_START = "thesis_initial"


@dataclass(frozen=True, eq=False)
class Contender:
    """One thing to score.

    Attributes:
        name: its label in tables and figures (a run's folder name, a file's stem, a baseline's name).
        kind: "baseline", "handset", "evolved" (a run folder) or "config" (a TOML file).
        config: the estimator configuration, of any family (None for a baseline).
        baseline: the baseline name ("zeros" or "gravity") or None.
        source: where it came from (a path, or "evo.estimator.climber.handset").
        evolved_for: the regime a run was evolved for (runs only; None when unknown).
        evolved_from: the configuration a run started from (runs seeded with the hand-set
            configs: the thesis's initial one), for S1.
        objective: the objective a run was evolved on (runs only; None when unknown).
        trained_on: the scenario set a run trained on (runs only; None when unknown).
        history: the run's history.csv, if it has one.
    """

    name: str
    kind: str
    config: Any = None
    baseline: str | None = None
    source: str = ""
    evolved_for: str | None = None
    evolved_from: str | None = None
    objective: str | None = None
    trained_on: str | None = None
    history: Path | None = None

    @property
    def target(self) -> Any:
        """What a worker runs: the config (for a baseline, its :class:`BaselineConfig`)."""
        return self.config if self.config is not None else BaselineConfig(self.baseline)  # type: ignore[arg-type]


def run_contender(folder: Path) -> Contender:
    """The contender of a run folder (read through :class:`~evo.search.folder.RunFolder`): its
    best.toml, named by the folder, with what its settings say it was evolved for. With a hall
    of fame, the settings, hall, evaluations and best.toml are checked against each other first
    (:mod:`evo.search.verify`)."""
    rf = RunFolder(folder)
    if not rf.path.is_dir():
        raise ConfigError(f"{folder}: no such run folder")
    if not rf.file("best.toml").is_file():
        if rf.file("settings.toml").is_file():
            raise ConfigError(f"{folder}: the run has no best.toml yet (no generation has finished)")
        raise ConfigError(f"{folder}: not a run folder (it has no best.toml)")
    config = load_config(rf.file("best.toml"))
    if rf.exists("hall_of_fame.csv"):  # what evo evolve wrote: checked against each other
        settings, rows = verified_hall(rf)
        check_best_toml(rf, settings, rows, config)  # best.toml is rank 1, with rank 1's score
    else:  # a folder made by hand around a best.toml: that file alone is what is compared
        settings = rf.settings()
    history = rf.file("history.csv")
    return Contender(
        name=rf.path.resolve().name, kind="evolved", config=config, source=str(folder),
        evolved_for=settings.regime, evolved_from=DEFAULT_START,
        objective=settings.objective, trained_on=settings.scenario_set,
        history=history if history.is_file() else None,
    )


def path_contender(text: str) -> Contender:
    """A contender from a command-line argument: a TOML config, a run folder or a preset's name."""
    path = Path(text)
    if not path.exists() and looks_like_name(text) and text in presets():
        return Contender(name=text, kind="config", config=load_config(text), source=f"preset {text}")
    if path.is_dir():
        return run_contender(path)
    if path.is_file() and path.suffix == ".toml":
        # a file called zeros.toml is a config, not the zeros baseline: its label says it is a file
        name = path.name if path.stem in BASELINES else path.stem
        return Contender(name=name, kind="config", config=load_config(path), source=str(path))
    if not path.exists():
        raise ConfigError(f"{text}: no such file or folder (give a .toml config, a run folder or a preset: "
                          f"{', '.join(presets())})")
    raise ConfigError(f"{text}: neither a .toml config nor a run folder (a folder with best.toml)")


def handset_contenders(folder: Path | None) -> list[Contender]:
    """Every hand-set configuration: the files ``folder/*.toml`` when there are any, else
    :data:`evo.estimator.climber.handset.HANDSET` (the same configurations, from code)."""
    files = sorted(Path(folder).glob("*.toml")) if folder is not None and Path(folder).is_dir() else []
    if files:
        # The order of evo.estimator.climber.handset first (the thesis's order), then any other files by name.
        rank = {n: i for i, n in enumerate(HANDSET)}
        files.sort(key=lambda p: (rank.get(p.stem, len(rank)), p.stem))
        return [Contender(name=p.stem, kind="handset", config=load_config(p), source=str(p)) for p in files]
    return [Contender(name=n, kind="handset", config=c, source="evo.estimator.climber.handset") for n, (c, _) in HANDSET.items()]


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
    seen = {Path(c.source).resolve() for c in out if c.kind == "handset" and c.source != "evo.estimator.climber.handset"}
    taken = {c.name for c in out}
    for c in [path_contender(p) for p in paths] + list(extra):
        if c.kind == "config" and Path(c.source).resolve() in seen:
            continue
        name = _unique(c.name, taken)
        taken.add(name)
        out.append(c if name == c.name else Contender(**{**c.__dict__, "name": name}))
    return out

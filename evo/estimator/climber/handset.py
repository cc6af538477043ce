"""The thesis's hand-set configurations (thesis: "Combining the error functions",
"Experimental results"; SPEC §5), as code that writes ``runs/handset/*.toml``
(``python -m evo.estimator.climber.handset``).

"base" is the thesis's base equation (the squared dynamic term with the domain
constraint); the others add what the thesis tried on top of it, at the weights it reported
best; "static_smooth" and "stateless_static" are the reduced estimators of hypotheses H2
and H3.
"""

from __future__ import annotations

from pathlib import Path

from evo.estimator.climber.config import ClimberConfig, ClimberEstimatorConfig, TermConfig, to_dict
from evo.tomlfile import write_toml

ONES3, ONES7 = (1.0,) * 3, (1.0,) * 7


def _config(static=(0.0, 2.0), domain=(1.0, 1.0), smooth0=(0.0, 1.0), smooth1=(0.0, 1.0),
            dynamic=(1.0, 2.0), climber: ClimberConfig = ClimberConfig()) -> ClimberEstimatorConfig:
    return ClimberEstimatorConfig(
        static=TermConfig(*static, ONES3), domain=TermConfig(*domain, ONES7),
        smooth0=TermConfig(*smooth0, ONES7), smooth1=TermConfig(*smooth1, ONES7),
        dynamic=TermConfig(*dynamic, ONES3), climber=climber,
    )


#: name -> (config, what the thesis says of it)
HANDSET: dict[str, tuple[ClimberEstimatorConfig, str]] = {
    "thesis_initial": (_config(smooth0=(0.01, 1.0), smooth1=(0.01, 1.0)),
                       "e_s0 + e_s1 + e_dyn^2 + domain: smoothness 0.01, domain 1 ('In initial testing ...')"),
    "base": (_config(), "the base equation: e_dyn^2 + domain (Appendix A, 'Performance with other error functions')"),
    "velocity_sq_0p1": (_config(smooth1=(0.1, 2.0)), "base + squared velocity constraint, w = 0.1 (reported optimum)"),
    "velocity_sq_0p05": (_config(smooth1=(0.05, 2.0)), "base + squared velocity constraint, w = 0.05 (reported optimum)"),
    "position_0p1": (_config(smooth0=(0.1, 1.0)), "base + position constraint, w = 0.1 (reported optimum for slow motion)"),
    "position_sq_0p05": (_config(smooth0=(0.05, 2.0)), "base + squared position constraint, w = 0.05 (reported optimum)"),
    "static_smooth": (_config(static=(1.0, 2.0), smooth0=(0.01, 1.0), smooth1=(0.01, 1.0), dynamic=(0.0, 2.0)),
                      "H2: static^2 + domain + smoothness 0.01, no dynamic term"),
    "stateless_static": (_config(static=(1.0, 2.0), dynamic=(0.0, 2.0), climber=ClimberConfig(stateless=True)),
                         "H3: static^2 + domain, every frame from the start pose, no history"),
}


def write_handset(folder: Path) -> list[Path]:
    """Write every hand-set configuration to ``folder/<name>.toml``."""
    paths = []
    for name, (config, note) in HANDSET.items():
        path = Path(folder) / f"{name}.toml"
        # The climber's own writer (what the registry's save_config does for this family), so
        # this module needs no registry, whose climber space imports it. The header keeps the
        # old module name: the committed files are these bytes.
        write_toml(path, to_dict(config), header=f"Hand-set configuration '{name}': {note}.\nWritten by evo.handset.")
        paths.append(path)
    return paths


if __name__ == "__main__":
    for p in write_handset(Path("runs/handset")):
        print(p)

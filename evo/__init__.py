"""evo: evolving the settings of an accelerometer arm-pose estimator.

Implements the thesis *Signal processing and pose estimation using accelerometers*
(Sondaar, Utrecht) as read in ``SPEC.md``: the arm model (``evo.arm``), the simulator and
fitness (``evo.fitness``), the estimator (``evo.estimator``) and the search over its
settings (``evo.search``).
"""

__version__ = "0.1.0"

"""Real motion capture (BVH) as scenarios (SPEC §7 mocap ground truth; issue 4).

``bvh`` reads BVH files and computes joint positions and orientations per frame; ``arm``
picks one arm, expresses it in a torso frame aligned with the model's axes and fits the
seven model angles; ``scenario`` turns a clip into a scenario (:class:`MocapSpec`) and
measures movement speed; ``stats`` prints the per-clip tables of ``docs/mocap.md``.
"""

from evo.mocap.errors import MocapError
from evo.mocap.bvh import CMU_UNIT, Motion, read_bvh
from evo.mocap.arm import ArmFit, ArmTrack, arm_track, find_arm, fit_arm
from evo.mocap.scenario import MocapSpec, clip_speed, shipped_clips, shipped_dir, speed_stats

__all__ = ["MocapError", "CMU_UNIT", "Motion", "read_bvh", "ArmFit", "ArmTrack", "arm_track", "find_arm",
           "fit_arm", "MocapSpec", "clip_speed", "shipped_clips", "shipped_dir", "speed_stats"]

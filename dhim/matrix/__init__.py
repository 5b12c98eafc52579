"""MATRIX, emulated (paper Sec. III, SPEC §7): the digital-twin tilt law, the counterweight
suspension on a treadmill and tilting platform in MuJoCo-Warp, and the Tables II-III protocol.

- ``twin``: pure functions — F/B/L/R rays, least-squares plane, (phi, theta), platform
  orientation, counterweight sizing.
- ``scene``: ``MatrixScene.spec_hook`` adds the testbed to the A1 model.
- ``rig``: ``MatrixRig`` (platform, belt, cable readings of a Simulator) and ``DigitalTwin``
  (the avatar on the virtual terrain and the law that drives the rig).
- ``virtual``: the four terrain scenes as the twin's virtual world.
- ``env``: ``MatrixEnv``, lunar_pronk's observations/terminations on the testbed.
- ``evaluate``: the protocol, Tables II and III (its command: dhim.cli.matrix_eval).
"""

from dhim.matrix.config import MatrixCfg, load_matrix_cfg
from dhim.matrix.twin import (
    counterweight_mass,
    fit_plane,
    normal_from_tilt,
    plane_normal,
    platform_quat,
    ray_offsets,
    tilt_command,
    tilt_from_normal,
)

__all__ = [
    "MatrixCfg",
    "counterweight_mass",
    "fit_plane",
    "load_matrix_cfg",
    "normal_from_tilt",
    "plane_normal",
    "platform_quat",
    "ray_offsets",
    "tilt_command",
    "tilt_from_normal",
]

"""The task's physical constants come from their one source: the stance and threshold heights
derived from the MJCF by the documented rule (dhim.envs.config.derived_heights), lunar gravity
from the task's sim config (the reward and the MATRIX scene read it there)."""

from __future__ import annotations

import pytest

from dhim.config import build_env_cfg, compose


def test_stance_and_threshold_heights_are_derived_from_the_mjcf_by_the_documented_rule():
    from dhim.envs.config import H_THR_MARGIN_M, derived_heights
    from dhim.sim.model import robot_com_heights

    stance, extended = robot_com_heights("assets/a1/a1.xml")
    assert 0.28 < stance < 0.29 and 0.34 < extended < 0.35  # the MJCF's CoM: standing, legs straight
    # the values the reward was tuned with, exactly
    assert derived_heights("assets/a1/a1.xml") == (0.28, 0.36)
    assert 0.36 - H_THR_MARGIN_M >= extended  # a full push-off stays "near the ground"
    ecfg = build_env_cfg(compose(["device=cpu", "terrain=plane"]), num_envs=1)
    assert ecfg.reward.h_stance_m is None and ecfg.reward.h_thr_m is None  # null = derived
    assert ecfg.task_heights() == (0.28, 0.36)
    over = build_env_cfg(compose(["device=cpu", "terrain=plane", "reward.h_thr_m=0.4"]), num_envs=1)
    assert over.task_heights() == (0.28, 0.4)  # an override is still possible


def test_lunar_gravity_has_one_source_the_task_sim_config():
    from dhim.matrix.config import load_matrix_cfg
    from dhim.matrix.scene import MatrixScene

    cfg = compose(["device=cpu", "terrain=plane"])
    assert "g_moon_mps2" not in cfg.reward
    assert load_matrix_cfg().suspension.target_gravity_mps2 is None  # null: the task's
    assert MatrixScene(load_matrix_cfg(), task_gravity_mps2=1.3).target_gravity_mps2 == 1.3
    assert MatrixScene(load_matrix_cfg(None, {"suspension": {"target_gravity_mps2": 1.1}}),
                       task_gravity_mps2=1.3).target_gravity_mps2 == 1.1
    assert MatrixScene(load_matrix_cfg()).target_gravity_mps2 == pytest.approx(1.62)

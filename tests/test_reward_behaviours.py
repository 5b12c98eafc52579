"""The reward pays most for pronking at h_cmd: scripted behaviours through the real env
(CPU physics, the env's own reward), per second of episode, under the default config and
the no_phase ablation. A formula can be exact and still pay for the wrong behaviour; this is
the check that it does not (the measured failure: shuffling at v_cmd out-earned jumping), and
that at v_cmd > 0 a pronk that travels at v_cmd is paid more than one in place."""

from __future__ import annotations

import math

import pytest
import torch

from dhim.config import build_env_cfg, compose
from dhim.envs import rewards
from dhim.eval.scripted import GRID_H_CMD_M, GRID_VX_CMD_MPS, PRONKS, run_behaviours, run_grid

GROUND_BOUND = ("stand", "shuffle", "bob", "rear")


@pytest.fixture(scope="module")
def grid():
    """Every behaviour at every command of the grid (h_cmd 0.5 / 0.575 / 0.65 x v_cmd 0 / 0.5),
    one world each (no noise, no DR: the worlds of one behaviour differ only by joint noise)."""
    cfg = build_env_cfg(compose(["device=cpu", "terrain=plane"]), num_envs=2)
    commands = [(v, h) for v in GRID_VX_CMD_MPS for h in GRID_H_CMD_M]
    return run_grid(cfg, commands, worlds_per_behaviour=1, seconds=10.0)


def test_pronk_is_the_best_paid_behaviour_at_every_command(grid):
    assert len(grid) == 6
    for cmd, r in grid.items():
        # pronking: the better paid of the in-place and the travelling pronk (at v_cmd 0 they are
        # one controller; a world of either falls now and then, see docs/task.md)
        best = max(PRONKS, key=lambda b: r[b]["return_per_s"])
        pronk = r[best]
        # the scripted pronk really pronks near h_cmd and survives
        assert pronk["jumps"] >= 4 and pronk["survived_s"] == pytest.approx(10.0), (cmd, best, pronk)
        assert pronk["apex_err_m"] < 0.05 and pronk["landing_success"] >= 0.8, (cmd, best, pronk)
        for other in ("stand", "shuffle", "bob"):
            assert r[other]["jumps"] == 0, (cmd, other)
        for other in GROUND_BOUND:
            # a clear margin, against what the other earns per second while it lasts
            assert pronk["return_per_s"] > 1.5 * r[other]["return_per_alive_s"], (cmd, best, other, r[other], pronk)
        # no ground-bound behaviour can beat velocity tracking's ceiling w_v per step (50/s)
        assert max(r[b]["return_per_alive_s"] for b in GROUND_BOUND) <= 50.0 + 1e-3, cmd
        assert pronk["rew_apex"] > 0.4 * pronk["return_per_s"], cmd  # what pays is the flight at h_cmd


def test_a_pronk_that_travels_at_v_cmd_is_paid_more_than_one_in_place(grid):
    for (vx, h), r in grid.items():
        if vx == 0:
            continue
        fwd, still = r["pronk_fwd"], r["pronk"]
        # still pronking, near h_cmd, landing level, for the whole episode
        assert fwd["jumps"] >= 4 and fwd["survived_s"] == pytest.approx(10.0), ((vx, h), fwd)
        assert fwd["apex_err_m"] < 0.05 and fwd["landing_success"] >= 0.8, ((vx, h), fwd)
        # at v_cmd: the trunk's mean forward speed over the 10 s (standing start included)
        assert abs(fwd["vx_mps"] - vx) <= 0.15, ((vx, h), fwd["vx_mps"])
        assert abs(still["vx_mps"]) < 0.1, ((vx, h), still["vx_mps"])
        # paid for it: velocity tracking near its ceiling (50/s), and more in all than the in-place
        # pronk earns per second while it lasts
        assert fwd["rew_velocity"] > 40.0 > 2 * still["rew_velocity"], ((vx, h), fwd, still)
        assert fwd["return_per_s"] > still["return_per_alive_s"] + 10.0, ((vx, h), fwd, still)


def test_no_phase_is_the_same_terms_without_gates():
    phase = build_env_cfg(compose(["device=cpu", "terrain=plane"]), num_envs=2).reward
    nop = build_env_cfg(compose(["device=cpu", "terrain=plane", "reward=no_phase"]), num_envs=2).reward
    assert phase.gated and not nop.gated
    assert {k: v for k, v in vars(phase).items() if k != "gated"} == {k: v for k, v in vars(nop).items() if k != "gated"}
    cfg = build_env_cfg(compose(["device=cpu", "terrain=plane", "reward=no_phase"]), num_envs=4)
    r = run_behaviours(cfg, worlds_per_behaviour=2, seconds=2.0, behaviours=("stand", "pronk"))
    # ungated: standing still earns the takeoff term exp(-k_z (v_z - v_thr)^2), at most
    # exp(-k_z v_thr^2) per step at v_z = 0 (the 2 s include the spawn's short drop and settling)
    v_thr = 0.5 * math.sqrt(2 * 1.62 * (0.575 - 0.28))
    ceiling = math.exp(-4.0 * v_thr ** 2) * 50.0
    assert 0.85 * ceiling <= r["stand"]["rew_takeoff"] <= ceiling * (1 + 1e-6)
    assert r["pronk"]["return_per_s"] > r["stand"]["return_per_s"]


def test_predicted_apex_and_apex_tracking_by_hand():
    t = torch.tensor
    # on the way up: h + v^2 / (2 g), with the world's own gravity
    apex = rewards.predicted_apex(t([0.40, 0.40]), t([0.81, 0.81]), t([True, True]), t([0.40, 0.40]), t([1.62, 0.81]))
    assert apex.tolist() == pytest.approx([0.40 + 0.81 ** 2 / 3.24, 0.40 + 0.81 ** 2 / 1.62])
    # on the way down: the highest point of this flight
    assert rewards.predicted_apex(t([0.45]), t([-0.5]), t([True]), t([0.58]), t([1.62])).item() == pytest.approx(0.58)
    # not in flight: only the ballistic part (no memory of an earlier jump)
    assert rewards.predicted_apex(t([0.30]), t([-0.1]), t([False]), t([0.60]), t([1.62])).item() == pytest.approx(0.30)
    assert rewards.apex_tracking(t([0.65]), t([0.55]), 0.1).item() == pytest.approx(math.exp(-1.0))

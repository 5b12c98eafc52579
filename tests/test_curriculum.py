"""Terrain curriculum bookkeeping: init, promotion/demotion rules, re-levelling, logging."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from dhim.terrain import CurriculumCfg, TerrainMap
from dhim.terrain.curriculum import TerrainCurriculum

ROWS, COLS = 5, 3
MAX_S = 20.0


def fake_map(rows: int = ROWS, cols: int = COLS) -> TerrainMap:
    """A TerrainMap with recognisable origins: (row, col, row * 10 + col)."""
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    origins = np.stack([r, c, r * 10 + c], axis=-1).astype(np.float32)
    return TerrainMap(
        heights_m=np.zeros((3, 3), np.float32),
        cell_size_m=0.1,
        patch_origins=origins,
        row_difficulty=np.linspace(0.0, 1.0, rows),
        col_types=np.arange(cols),
        size_m=(0.2, 0.2),
    )


def make(num_envs: int = 12, seed: int = 0, enabled: bool = True, **cfg) -> TerrainCurriculum:
    g = torch.Generator().manual_seed(seed)
    return TerrainCurriculum(CurriculumCfg(**cfg), num_envs, fake_map(), "cpu", generator=g, enabled=enabled)


def set_levels(cur: TerrainCurriculum, levels) -> None:
    cur.levels = torch.as_tensor(levels, dtype=torch.long)


def test_initial_levels_and_columns():
    cur = make(num_envs=3000, max_init_level=2)
    assert cur.levels.dtype == torch.long and cur.levels.shape == (3000,)
    assert cur.levels.min() == 0 and cur.levels.max() == 2  # uniform in [0, max_init_level]
    counts = torch.bincount(cur.levels, minlength=ROWS)
    assert counts[3:].sum() == 0 and counts[:3].min() > 900
    # Columns: contiguous, evenly sized blocks.
    assert torch.all(cur.cols[1:] >= cur.cols[:-1])
    col_counts = torch.bincount(cur.cols, minlength=COLS)
    assert col_counts.tolist() == [1000, 1000, 1000]
    odd = make(num_envs=10)
    assert odd.cols.tolist() == [0, 0, 0, 0, 1, 1, 1, 2, 2, 2]
    # Beyond the grid: clamped to the top row.
    assert make(num_envs=500, max_init_level=99).levels.max() == ROWS - 1


def test_disabled_starts_over_all_rows_and_never_moves():
    cur = make(num_envs=2000, enabled=False, max_init_level=0)
    assert set(cur.levels.tolist()) == set(range(ROWS))
    before = cur.levels.clone()
    n = cur.num_envs
    cur.update(torch.ones(n, dtype=torch.bool), torch.full((n,), MAX_S), MAX_S, torch.ones(n), torch.full((n,), 10.0))
    cur.update(torch.ones(n, dtype=torch.bool), torch.zeros(n), MAX_S, torch.zeros(n), torch.zeros(n))
    assert torch.equal(cur.levels, before)


def test_promotion_and_demotion_rules():
    cfg = dict(promote_survival_frac=0.9, promote_landing_success=0.8, promote_min_jumps=8, demote_survival_frac=0.5,
               demote_landing_success=0.4)
    nan = float("nan")
    cases = [
        # survival_s, landing, landed jumps, expected step
        (20.0, 0.9, 10, +1),  # survived and landed its jumps: promote
        (18.0, 0.8, 8, +1),  # thresholds inclusive
        (20.0, 1.0, 7, 0),  # landed well, too few jumps: stay
        (17.9, 0.9, 10, 0),  # survived most, not enough: stay
        (20.0, 0.7, 10, 0),  # landing between thresholds: stay
        (20.0, nan, 0, -1),  # stood the whole episode, never jumped: demote (it used to stay)
        (5.0, nan, 0, -1),  # no landing and fell early: demote
        (9.9, 0.95, 10, -1),  # fell before half: demote even with good landings
        (20.0, 0.3, 10, -1),  # survived but landings bad: demote
        (10.0, 0.4, 3, 0),  # both exactly at the demote thresholds: stay
    ]
    cur = make(num_envs=len(cases), **cfg)
    set_levels(cur, [2] * len(cases))
    survival = torch.tensor([c[0] for c in cases])
    landing = torch.tensor([c[1] for c in cases])
    jumps = torch.tensor([float(c[2]) for c in cases])
    cur.update(torch.ones(len(cases), dtype=torch.bool), survival, MAX_S, landing, jumps)
    assert cur.levels.tolist() == [2 + c[3] for c in cases]


def test_only_done_envs_move():
    cur = make(num_envs=6)
    set_levels(cur, [1, 1, 1, 1, 1, 1])
    done = torch.tensor([True, False, True, False, True, False])
    survival = torch.tensor([20.0, 20.0, 1.0, 1.0, 20.0, 20.0])
    landing = torch.tensor([1.0, 1.0, 1.0, 1.0, 0.6, 0.0])
    cur.update(done, survival, MAX_S, landing, torch.full((6,), 10.0))
    assert cur.levels.tolist() == [2, 1, 0, 1, 1, 1]


def test_never_below_zero():
    cur = make(num_envs=4)
    set_levels(cur, [0, 0, 1, 0])
    n = 4
    for _ in range(3):
        cur.update(torch.ones(n, dtype=torch.bool), torch.zeros(n), MAX_S, torch.zeros(n), torch.zeros(n))
    assert cur.levels.tolist() == [0, 0, 0, 0]


def test_past_the_top_goes_to_a_random_level():
    n = 4000
    cur = make(num_envs=n, seed=3)
    set_levels(cur, [ROWS - 1] * (n // 2) + [ROWS - 2] * (n // 2))
    cur.update(torch.ones(n, dtype=torch.bool), torch.full((n,), MAX_S), MAX_S, torch.ones(n), torch.full((n,), 10.0))
    top_half, below = cur.levels[: n // 2], cur.levels[n // 2 :]
    assert torch.all(below == ROWS - 1)  # just promoted to the top, not past it
    assert top_half.min() >= 0 and top_half.max() <= ROWS - 1
    counts = torch.bincount(top_half, minlength=ROWS).float()
    assert counts.min() > 0.8 * (n // 2) / ROWS  # uniform over all rows, top included
    # Deterministic in the generator.
    again = make(num_envs=n, seed=3)
    set_levels(again, [ROWS - 1] * (n // 2) + [ROWS - 2] * (n // 2))
    again.update(torch.ones(n, dtype=torch.bool), torch.full((n,), MAX_S), MAX_S, torch.ones(n), torch.full((n,), 10.0))
    assert torch.equal(again.levels, cur.levels)


def test_origins_histogram_mean():
    cur = make(num_envs=9)
    set_levels(cur, [0, 4, 2, 2, 3, 1, 4, 4, 0])
    o = cur.env_origins()
    assert o.shape == (9, 3) and o.dtype == torch.float32
    assert torch.equal(o[:, 0].long(), cur.levels) and torch.equal(o[:, 1].long(), cur.cols)
    assert torch.equal(o[:, 2], (cur.levels * 10 + cur.cols).float())
    hist = cur.level_histogram()
    assert hist.dtype == torch.float32 and hist.tolist() == [2.0, 1.0, 2.0, 1.0, 3.0]
    mean = cur.mean_level()
    assert mean.dim() == 0 and mean.item() == pytest.approx(20 / 9)
    assert torch.allclose(cur.env_difficulty(), cur.levels.float() / (ROWS - 1))


def test_config_validation():
    from dhim.utils.config import ConfigError, from_dict

    with pytest.raises(ConfigError, match=r"curriculum\.promote_landing_success"):
        from_dict(CurriculumCfg, {"promote_landing_success": 1.5}, "curriculum")
    with pytest.raises(ConfigError, match=r"curriculum\.demote_landing_success"):
        from_dict(CurriculumCfg, {"demote_landing_success": 0.9}, "curriculum")
    with pytest.raises(ConfigError, match=r"curriculum\.promote_min_jumps"):
        from_dict(CurriculumCfg, {"promote_min_jumps": 0}, "curriculum")
    assert dataclasses.asdict(from_dict(CurriculumCfg, {}, "curriculum")) == dataclasses.asdict(CurriculumCfg())


def test_a_checkpoints_levels_are_restored_where_they_fit():
    """A resume goes on from the levels the run had reached (DhimRunner saves state_dict()), not from
    the initial draw; a checkpoint of another env count or grid leaves the drawn levels."""
    src = make(num_envs=12, seed=0)
    set_levels(src, [4, 3, 2, 1, 0, 4, 3, 2, 1, 0, 4, 4])
    state = src.state_dict()
    dst = make(num_envs=12, seed=1, max_init_level=0)
    assert dst.levels.eq(0).all()
    msg = dst.load_state_dict(state)
    assert "restored" in msg and torch.equal(dst.levels, src.levels) and torch.equal(dst.cols, src.cols)
    assert torch.equal(dst.env_origins(), src.env_origins())
    state["levels"][0] = 0  # the state is a copy: saving it does not alias the live levels
    assert int(src.levels[0]) == 4
    other = make(num_envs=6, seed=1, max_init_level=0)
    msg = other.load_state_dict(src.state_dict())
    assert "not restored" in msg and "12 envs" in msg and other.levels.eq(0).all()

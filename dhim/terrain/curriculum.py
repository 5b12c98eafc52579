"""Per-env terrain level bookkeeping (pure torch, no host synchronisation).

Each env lives on one patch: a fixed column (its terrain type; envs spread evenly over the
columns, as legged_gym) and a level (row = difficulty) that moves with how its episodes went.
legged_gym moves robots by the distance walked, which means nothing for pronking in place;
here an episode counts as

- **solved** (promote one level) if the robot survived ``>= promote_survival_frac`` of the
  maximum episode length, landed ``>= promote_min_jumps`` jumps **and** its landing-success
  rate was ``>= promote_landing_success``;
- **failed** (demote one level) if it survived ``< demote_survival_frac`` of the maximum **or**
  its landing success was ``< demote_landing_success``, where an episode without a landed jump
  (NaN rate: no touchdown of a jump; the drop after an air spawn is none) counts as 0 — a
  policy that stands never climbs, it is sent down.

With demote thresholds <= promote thresholds (validated) an episode cannot be both. Past the
top level an env is sent to a random level in [0, num_rows) (legged_gym: "robots that solve
the last level are sent to a random one"), so the top stays populated without saturating;
levels never go below 0. ``enabled=False`` ("random" terrain kind): levels start uniform over
all rows and never change.
"""

from __future__ import annotations

import torch

from dhim.terrain.config import CurriculumCfg, TerrainMap


class TerrainCurriculum:
    """Levels and columns of ``num_envs`` envs on ``terrain``; ``generator`` (optional) must live
    on ``device`` and makes the initial and re-levelling draws reproducible."""

    def __init__(
        self,
        cfg: CurriculumCfg,
        num_envs: int,
        terrain: TerrainMap,
        device: torch.device | str,
        generator: torch.Generator | None = None,
        enabled: bool = True,
    ) -> None:
        cfg.validate("curriculum")
        self.cfg = cfg
        self.num_envs = int(num_envs)
        self.device = torch.device(device)
        self.generator = generator
        self.enabled = bool(enabled)
        self.num_rows = terrain.num_rows
        self.num_cols = terrain.num_cols
        self.patch_origins = torch.as_tensor(terrain.patch_origins, dtype=torch.float32, device=self.device)
        self.row_difficulty = torch.as_tensor(terrain.row_difficulty, dtype=torch.float32, device=self.device)
        top = min(cfg.max_init_level, self.num_rows - 1) if self.enabled else self.num_rows - 1
        self.levels: torch.Tensor = torch.randint(
            0, top + 1, (self.num_envs,), device=self.device, generator=generator, dtype=torch.long
        )
        # Env i -> column floor(i * num_cols / num_envs): contiguous, evenly sized blocks.
        self.cols: torch.Tensor = torch.div(
            torch.arange(self.num_envs, device=self.device) * self.num_cols, self.num_envs, rounding_mode="floor"
        ).to(torch.long)

    def update(
        self,
        done: torch.Tensor,
        survival_s: torch.Tensor,
        max_episode_s: float,
        landing_success: torch.Tensor,
        jumps: torch.Tensor,
    ) -> None:
        """Move the levels of the envs whose episode just ended (``done``); others stay.
        ``landing_success``: the episode's rate (NaN where no jump landed); ``jumps``: its
        landed jumps."""
        if not self.enabled:
            return
        c = self.cfg
        done = done.to(device=self.device, dtype=torch.bool)
        survival_s = survival_s.to(self.device)
        landing = torch.nan_to_num(landing_success.to(self.device), nan=0.0)  # no landed jump: 0
        jumps = jumps.to(self.device)
        promote = ((survival_s >= c.promote_survival_frac * max_episode_s) & (landing >= c.promote_landing_success)
                   & (jumps >= c.promote_min_jumps))
        demote = (survival_s < c.demote_survival_frac * max_episode_s) | (landing < c.demote_landing_success)
        demote = demote & ~promote
        step = promote.long() - demote.long()
        new = self.levels + torch.where(done, step, torch.zeros_like(step))
        relevel = torch.randint(
            0, self.num_rows, (self.num_envs,), device=self.device, generator=self.generator, dtype=torch.long
        )
        new = torch.where(new >= self.num_rows, relevel, new.clamp_min(0))
        self.levels.copy_(new)  # in place: views and captured graphs keep seeing the levels

    def state_dict(self) -> dict:
        """What a checkpoint keeps of the curriculum: each env's level and the grid's shape (the columns
        follow from the env index and the grid)."""
        return {"levels": self.levels.cpu().clone(), "num_rows": self.num_rows, "num_cols": self.num_cols}

    def load_state_dict(self, state: dict) -> str:
        """Take a checkpoint's levels (a resume: the curriculum goes on where it stopped, not from the
        initial levels 0..max_init_level). They are taken only where they fit: the same number of envs and
        the same grid (else the levels stay as drawn). Returns what was done, for the log; the envs move
        to their restored patch at their next reset."""
        n, rows, cols = int(state["levels"].numel()), int(state["num_rows"]), int(state["num_cols"])
        if (n, rows, cols) != (self.num_envs, self.num_rows, self.num_cols):
            return (f"terrain levels not restored: the checkpoint's {n} envs on a {rows} x {cols} grid, "
                    f"this run's {self.num_envs} on {self.num_rows} x {self.num_cols} (initial levels drawn)")
        self.levels.copy_(state["levels"].to(self.device))  # in place, as update()
        return f"terrain levels restored (mean level {float(self.mean_level()):.2f}; each env moves there at its next reset)"

    def env_origins(self) -> torch.Tensor:
        """(num_envs, 3) world spawn point of each env: its patch's centre at terrain height."""
        return self.patch_origins[self.levels, self.cols]

    def env_difficulty(self) -> torch.Tensor:
        """(num_envs,) difficulty d of each env's current level."""
        return self.row_difficulty[self.levels]

    def level_histogram(self) -> torch.Tensor:
        """(num_rows,) float count of envs per level (index_add_: no host sync, unlike bincount)."""
        hist = torch.zeros(self.num_rows, device=self.device)
        return hist.index_add_(0, self.levels, torch.ones(self.num_envs, device=self.device))

    def mean_level(self) -> torch.Tensor:
        """0-d tensor: the mean level over envs."""
        return self.levels.float().mean()

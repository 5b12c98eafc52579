"""The paper's evaluation metrics (Table I), accumulated over batched episodes.

- state-estimation MSE of v_z, v_x, v_y (base frame, m/s) and h (CoM height above the
  terrain, m) against simulator truth, over every step of every evaluated episode;
- survival time: seconds until a fall (termination other than the time-out), 20 s at most;
- landing success rate: share of the jumps' touchdowns with |roll| and |pitch| within the
  landing tolerance (0.25 rad by default);
- peak-height error: mean over jumps of |max CoM height of the flight - h_cmd| (m);
- jumps per episode and the share of episodes with at least one jump (ours, beside the paper's
  columns): a policy that stands survives every episode and must not read as one that pronks.
- the failed landings by cause (ours, in their own table and the CSV): the shares of the landings
  beyond the tolerance nose up, nose down and rolled (one landing may count twice).

Survival, landing success, height error and jumps come with one standard error over the episodes
(``"<column> SE"``; the tables print ``value ± SE``): the episodes are the independent units, so the
per-jump columns' errors are a ratio's (the delta method over episodes), not a count of jumps.

A jump is a flight of the policy's (dhim/envs/jumps.py: >= min_air_steps policy steps with no
foot down, rising above h_thr); a landing is a jump's touchdown, so landings = jumps and the
jump count is the one counter of both (the env's ``last_episode["landings"]`` is an alias).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from dhim.envs.jumps import LANDING_FAILS, landing_fail_summary, landing_summary

ESTIMATES = ("v_x", "v_y", "v_z", "h")  #: order of the estimator outputs and of est_target
TABLE_COLUMNS = ("v_z MSE", "v_x MSE", "v_y MSE", "h MSE", "Survival (s)", "Landing SR (%)", "Height Err. (m)",
                 "Jumps/ep.", "Jumped (%)")
#: the columns that get a standard error over episodes (the summary's ``"<column> SE"``)
SE_COLUMNS = ("Survival (s)", "Landing SR (%)", "Height Err. (m)", "Jumps/ep.")
#: ours, beside Table I: the failed landings by cause (dhim.envs.jumps.LANDING_FAILS), shares of all landings
FAIL_COLUMNS = tuple(LANDING_FAILS.values())


def mean_se(x: torch.Tensor) -> float:
    """The standard error of the mean of per-episode values (NaN under two episodes)."""
    n = x.numel()
    return float(x.float().std() / n ** 0.5) if n > 1 else float("nan")


def ratio_se(a: torch.Tensor, b: torch.Tensor) -> float:
    """The standard error of sum(a) / sum(b) over episodes (per-episode totals a, b; e.g. apex error and
    jumps): the delta method, sqrt(sum((a_i - R b_i)^2) / (n (n - 1))) / mean(b). NaN under two
    episodes or without any b."""
    n, tb = a.numel(), float(b.sum())
    if n < 2 or tb <= 0:
        return float("nan")
    r = float(a.sum()) / tb
    return float(((a - r * b).square().sum() / (n * (n - 1))).sqrt()) / (tb / n)


@dataclass
class EpisodeMetrics:
    """Accumulates per-episode results and per-step estimation errors for a batch of envs
    that each run exactly one evaluated episode (envs are masked out once done)."""

    num_envs: int
    device: str | torch.device = "cpu"
    sq_err: torch.Tensor = field(init=False)
    steps: torch.Tensor = field(init=False)
    active: torch.Tensor = field(init=False)
    result: dict[str, torch.Tensor] = field(init=False)

    KEYS = ("survival_s", "time_out", "jumps", "landing_successes", "apex_err_sum", *LANDING_FAILS)  # landings = jumps

    def __post_init__(self) -> None:
        n, dev = self.num_envs, self.device
        self.sq_err = torch.zeros(n, 4, device=dev)
        self.steps = torch.zeros(n, device=dev)
        self.active = torch.ones(n, dtype=torch.bool, device=dev)
        self.result = {k: torch.zeros(n, device=dev) for k in self.KEYS}

    def add_estimates(self, estimates: torch.Tensor | None, truth: torch.Tensor) -> None:
        if estimates is None:
            return
        a = self.active.float().unsqueeze(-1)
        self.sq_err += a * (estimates - truth).square()
        self.steps += self.active.float()

    def add_episode_ends(self, dones: torch.Tensor, episode: dict[str, torch.Tensor]) -> None:
        newly = dones & self.active
        for k in self.KEYS:
            self.result[k] = torch.where(newly, episode[k].float(), self.result[k])
        self.active = self.active & ~dones

    @property
    def all_done(self) -> bool:
        return not bool(self.active.any())

    def summary(self, select: torch.Tensor | None = None) -> dict[str, float]:
        """Table-I quantities over the envs in ``select`` (bool (N,), default all)."""
        m = torch.ones(self.num_envs, dtype=torch.bool, device=self.sq_err.device) if select is None else select
        r = {k: v[m] for k, v in self.result.items()}
        out: dict[str, float] = {}
        steps = self.steps[m].sum()
        for i, name in enumerate(ESTIMATES):
            out[f"{name} MSE"] = float(self.sq_err[m, i].sum() / steps) if steps > 0 else float("nan")
        out["Survival (s)"] = float(r["survival_s"].mean()) if m.any() else float("nan")
        out.update(landing_summary(r["jumps"].sum(), r["landing_successes"].sum(), r["apex_err_sum"].sum()))
        out.update(landing_fail_summary(r["jumps"].sum(), {k: r[k].sum() for k in LANDING_FAILS}))
        out["episodes"] = int(m.sum())
        out["time-outs (%)"] = float(100.0 * r["time_out"].mean()) if m.any() else float("nan")
        out["Jumps/ep."] = float(r["jumps"].mean()) if m.any() else float("nan")
        out["Jumped (%)"] = float(100.0 * (r["jumps"] > 0).float().mean()) if m.any() else float("nan")
        out["Survival (s) SE"] = mean_se(r["survival_s"])
        out["Jumps/ep. SE"] = mean_se(r["jumps"])
        out["Landing SR (%) SE"] = 100.0 * ratio_se(r["landing_successes"], r["jumps"])
        out["Height Err. (m) SE"] = ratio_se(r["apex_err_sum"], r["jumps"])
        return out


def format_table(rows: list[tuple[str, dict[str, float]]], columns=TABLE_COLUMNS, first="Method") -> str:
    """A Markdown table, one row per (label, summary); a column whose ``"<column> SE"`` the summary
    holds reads ``value ± SE``."""

    def fmt(c: str, v: float) -> str:
        if v != v:  # NaN: not measured (e.g. no estimator)
            return "—"
        if "MSE" in c:
            return f"{v:.4f}"
        if "%" in c:
            return f"{v:.1f}"
        if "(m)" in c:
            return f"{v:.3f}"
        if isinstance(v, int):
            return str(v)
        return f"{v:.2f}"

    head = f"| {first} | " + " | ".join(columns) + " |"
    sep = "|" + "---|" * (len(columns) + 1)

    def cell(c: str, s: dict) -> str:
        v, se = s.get(c, float("nan")), s.get(f"{c} SE", float("nan"))
        return fmt(c, v) if v != v or se != se else f"{fmt(c, v)} ± {fmt(c, se)}"

    body = [f"| {label} | " + " | ".join(cell(c, s) for c in columns) + " |" for label, s in rows]
    return "\n".join([head, sep, *body])

"""The imitation (DAgger) config: the defaults and schema of the ``imitation`` group of
``dhim-imitate`` (configs/imitate.yaml). Light on purpose (no torch): dhim.config stores it as
the Hydra schema node ``schema/imitation``, as it does the other groups' dataclasses."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from dhim.envs.scripted_limits import OPTION_BOUNDS, PRONKS, RAMP_FROM, bound_error
from dhim.utils.config import ConfigError

#: the scripted behaviours a student may imitate (dhim.envs.scripted's pronks)
TEACHERS = PRONKS

#: the teacher's label options: ScriptedController's keyword -> (ImitationCfg's key, the value where a
#: checkpoint's imitation keys lack it: a run not started from an imitation, or one made before the key
#: existed, labels as it was made). One table for the imitation (ImitationCfg.teacher_options) and a
#: fine-tune's behaviour-cloning term (teacher_options_of, DhimRunner.bc_labels): a new option is one row
TEACHER_OPTION_KEYS: dict[str, tuple[str, bool | int | float]] = {
    "push_until_liftoff": ("teacher_pushes_until_liftoff", True),
    "push_hold_steps": ("teacher_push_hold_steps", 0),
    "h_offset": ("teacher_h_offset", 0.0),
    "roll_gain": ("teacher_roll_gain", 0.0),
    "ramp": ("teacher_ramps", False),
    "ramp_from": ("teacher_ramp_from", RAMP_FROM),
    "h_offset_per_mps": ("teacher_h_offset_per_mps", 0.0),
    "flight_level_gain": ("teacher_flight_level_gain", 0.0),
}


def teacher_options_of(imitation: Mapping) -> dict:
    """ScriptedController's label keywords from a checkpoint's imitation keys (its provenance's
    ``imitation``; {} for a run not started from an imitation), TEACHER_OPTION_KEYS' value where one is
    missing. Never the per-landing corrections (``adapt``): the caller decides those."""
    return {kw: type(missing)(imitation.get(key, missing)) for kw, (key, missing) in TEACHER_OPTION_KEYS.items()}


def imitation_keys_of(provenance: Mapping | None) -> dict:
    """The imitation keys of the imitation a checkpoint descends from: its provenance's ``imitation``, or,
    for a PPO run started from one (``init=``, perhaps a fine-tune of a fine-tune), its ``init_provenance``'s,
    followed down the chain; {} where the chain holds no imitation (PPO from scratch)."""
    seen = 0
    while provenance and seen < 100:  # (a chain of fine-tunes; the bound guards a malformed, cyclic dict)
        if provenance.get("imitation") is not None:
            return dict(provenance["imitation"])
        provenance, seen = provenance.get("init_provenance"), seen + 1
    return {}


@dataclass
class ImitationCfg:
    """DAgger from a scripted teacher into the actor, estimator, normalizers and critic that PPO
    trains (dhim.algo.imitation). A round is one rollout of ``steps_per_round`` policy steps in
    every world, then one update on the aggregated dataset.

    The collection env is the task's (the checkpoint is for the task: its config is the training
    config) with the teacher's command and terrain distribution: ``vx_range_mps`` and
    ``terrain_types`` / ``max_level`` (on a heightfield: the worlds live on those columns, at
    levels 0..max_level, no curriculum), where the teacher is reliable.
    """

    teacher: str = "pronk_fwd"
    #: the teacher corrects its push-off, lean and pitch shift after every landing (hidden state the
    #: student cannot observe); False: each follows the commands alone (ScriptedController.adapt)
    teacher_adapts: bool = False
    #: the teacher's push-off goes on while a foot is on the ground (up to the retry), not for a fixed
    #: number of steps (ScriptedController.push_until_liftoff): the label a student that pushed late or
    #: weakly needs is "push", where the clock said "hold the nominal pose"
    teacher_pushes_until_liftoff: bool = True
    #: the teacher's extension is held this many steps past its push-off, on the ground or in the air
    #: (ScriptedController.push_hold_steps): the label's drop to the nominal pose no longer comes at the
    #: lift-off, which the student cannot see
    teacher_push_hold_steps: int = 6
    #: the teacher's push-off is sized for an apex of h_cmd + this [m] (ScriptedController.h_offset), in
    #: its labels and its executed steps; the student still sees h_cmd. The student's push is a short
    #: copy of its labels (apex ~0.11 m below h_cmd, docs/imitation.md): a harder push in the labels
    teacher_h_offset: float = 0.07
    #: ... and this more per m/s of |v_x^cmd| (ScriptedController.h_offset_per_mps): the same push flies
    #: lower travelling (the ramping teacher alone: ~0.1 m lower at 0.7 m/s than at 0.3)
    teacher_h_offset_per_mps: float = 0.0
    #: in stance, travelling, the legs of the teacher's side that is down (by the trunk's roll) shorten
    #: by this per rad of roll, the other side's lengthen (ScriptedController.roll_gain, 0 ... 2): on the
    #: plane at v_x^cmd 0.2 the teacher's falls were roll tilts, 0.39 per 20 s without, 0.03 at 0.5
    teacher_roll_gain: float = 0.0
    #: coming down, the teacher's legs meet the ground as under a level trunk: thighs and leg lengths follow
    #: the trunk's pitch and roll, this times the full compensation (ScriptedController.flight_level_gain,
    #: 0 ... 2): on perlin_flat (levels 0-5) the teacher's falls per 20 s 3.03 at 0, 0.88 at 1 (with roll_gain 1)
    teacher_flight_level_gain: float = 0.0
    #: the teacher's labels change at every step of a cycle but the flight's (ScriptedController.ramp): the
    #: crouch deepens from half its depth to all of it, the held extension shrinks to the nominal pose once
    #: airborne. Its clock (steps since the touchdown), which decides its action and which the policy does
    #: not observe, is then readable from the policy's last action (docs/imitation.md)
    teacher_ramps: bool = False
    #: with teacher_ramps: the crouch's first step's share of its full depth, 0 ... 0.95
    #: (ScriptedController.ramp_from); nearer 1 a deeper crouch on average, labels closer together
    teacher_ramp_from: float = RAMP_FROM
    #: the defaults (rounds, steps_per_round, actor_steps, final_actor_steps and the teacher's keys
    #: above) are the recipe of the shipped checkpoint: on this project's 2-core CPU (64 worlds) ~33 min.
    #: More, shorter rounds fit the student's own states better than 12 rounds of 250 steps with 1000
    #: actor steps each (docs/imitation.md, 2026-12-21: Table I 3.95 against 2.85 jumps per episode)
    rounds: int = 20
    #: policy steps per world per round (50 Hz); the rollout is num_envs x steps_per_round samples
    steps_per_round: int = 400
    #: the teacher's share of the executed actions in round r (per world and step, drawn at random);
    #: the last value holds for the later rounds. 1.0: plain behaviour cloning of the teacher's states.
    #: A floor above 0: with beta 0 from round 6 on, the student's jumps fell round after round
    #: (12 -> 5 per 20 s by round 9) while its behaviour loss rose (docs/imitation.md)
    beta: list[float] = field(default_factory=lambda: [1.0, 0.6, 0.4, 0.25, 0.15, 0.1])
    #: the Gaussian's std while the student collects, and stored in the checkpoint (action units)
    student_std: float = 0.05
    #: action regression: the Gaussian's mean against the teacher's action, over the aggregate
    loss: str = "mse"
    #: the weight of the teacher's push-off steps in the behaviour loss (1: unweighted). They are ~7 %
    #: of a pronk's steps and decide its height: unweighted, the student's push came out too weak
    #: (apexes 0.37-0.51 m for h_cmd 0.575, docs/imitation.md)
    push_weight: float = 4.0
    learning_rate: float = 1.0e-3
    #: gradient steps per round, each on a minibatch drawn at random from the whole aggregate (a
    #: fixed cost per round; epochs over a growing aggregate would make the run quadratic in rounds)
    actor_steps: int = 500
    #: extra gradient steps after the run's last round, on its final aggregate: the per-round fit
    #: stops short (on the plane's 64 k samples of 4 rounds, 4000 steps on the student's own input
    #: cut the crouch's loss from 0.35 to 0.13 and the push's from 0.083 to 0.018, docs/imitation.md)
    final_actor_steps: int = 3000
    mini_batch_size: int = 4096
    #: the estimator's own losses (DHPPO's L_DH, dhim.algo.ppo.train_estimator) over the aggregate
    estimator_steps: int = 20
    #: > 0: the behaviour loss's gradient also trains the estimator's latents h_s, h_l (its estimates v, h
    #: stay its regression's alone) at this lr, beside its own losses; 0: it does not (the estimator learns
    #: from its own losses only, as under PPO). The teacher's action is a function of its phase clock (steps
    #: since the touchdown), which o_t does not show: fitted on [o_t, z_t] with z_t from the estimator's own
    #: losses, held-out label error 0.064; with the clock added 0.0003 (docs/imitation.md). The history the
    #: estimator reads holds the clock (the last actions); this makes the latents carry it. PPO's update
    #: never trains the estimator this way (SPEC); fine-tune such a checkpoint with init_hold_inputs=true
    estimator_behavior_lr: float = 0.0
    #: the critic, fitted to the returns (GAE targets, the algo's gamma and lam) of each round's
    #: rollout under the env's reward: the student's, once beta is 0
    critic_learning_rate: float = 1.0e-3
    critic_epochs: int = 4
    #: the aggregate keeps the newest rounds up to this many samples
    max_samples: int = 1_000_000
    save_interval: int = 2
    #: the teacher's commands (null: the task's)
    vx_range_mps: list[float] | None = field(default_factory=lambda: [0.0, 0.5])
    h_cmd_range_m: list[float] | None = None
    #: the collection's terrain: a terrain preset (configs/terrain/; null: the task's terrain); on a
    #: heightfield the worlds stay on the ``terrain_types`` columns (null: all) at levels 0..max_level
    terrain: str | None = "plane"
    terrain_types: list[str] | None = field(default_factory=lambda: ["pure_flat", "perlin_flat", "smooth_slope"])
    max_level: int | None = 5
    #: a sim2real preset for the collection (null: the task's, dr_pd by default): the teacher is
    #: reliable without the gravity DR and the pushes (docs/imitation.md)
    sim2real: str | None = "none"
    #: only measure the teacher in the collection env (one table, nothing written)
    teacher_only: bool = False

    def beta_at(self, r: int) -> float:
        return float(self.beta[min(r, len(self.beta) - 1)])

    def teacher_options(self) -> dict:
        """ScriptedController's label keywords for this config's teacher keys (TEACHER_OPTION_KEYS)."""
        return {kw: getattr(self, key) for kw, (key, _) in TEACHER_OPTION_KEYS.items()}

    def validate(self, path: str = "imitation") -> None:
        if self.teacher not in TEACHERS:
            raise ConfigError(f"{path}.teacher: {self.teacher!r} is not a scripted pronk ({', '.join(TEACHERS)})")
        for key in ("rounds", "steps_per_round", "actor_steps", "mini_batch_size", "critic_epochs", "max_samples",
                    "save_interval"):
            v = getattr(self, key)
            if int(v) != v or v < (0 if key == "rounds" else 1):
                raise ConfigError(f"{path}.{key} must be a positive integer, got {v!r}")
        for kw, (key, _) in TEACHER_OPTION_KEYS.items():
            if kw in OPTION_BOUNDS and (msg := bound_error(kw, getattr(self, key), f"{path}.{key}")) is not None:
                raise ConfigError(msg)
        if int(self.final_actor_steps) != self.final_actor_steps or self.final_actor_steps < 0:
            raise ConfigError(f"{path}.final_actor_steps must be an integer >= 0, got {self.final_actor_steps!r}")
        if not self.estimator_behavior_lr >= 0.0:
            raise ConfigError(f"{path}.estimator_behavior_lr must be >= 0 (0: the behaviour loss does not train the "
                              f"estimator), got {self.estimator_behavior_lr!r}")
        if self.estimator_steps < 0:
            raise ConfigError(f"{path}.estimator_steps must be >= 0, got {self.estimator_steps}")
        if not self.beta or any(not 0.0 <= b <= 1.0 for b in self.beta):
            raise ConfigError(f"{path}.beta must be a non-empty list of values in [0, 1], got {self.beta}")
        if not self.push_weight > 0.0:
            raise ConfigError(f"{path}.push_weight must be > 0, got {self.push_weight}")
        if not self.student_std > 0.0:
            raise ConfigError(f"{path}.student_std must be > 0, got {self.student_std}")
        if self.loss not in ("mse", "huber"):
            raise ConfigError(f"{path}.loss must be 'mse' or 'huber', got {self.loss!r}")
        for key in ("vx_range_mps", "h_cmd_range_m"):
            r = getattr(self, key)
            if r is not None and (len(r) != 2 or r[0] > r[1]):
                raise ConfigError(f"{path}.{key} must be [min, max] with min <= max (or null), got {r}")
        if self.max_level is not None and self.max_level < 0:
            raise ConfigError(f"{path}.max_level must be >= 0 (or null), got {self.max_level}")
        if self.terrain_types is not None and not self.terrain_types:
            raise ConfigError(f"{path}.terrain_types: name at least one type (or null for the task's)")

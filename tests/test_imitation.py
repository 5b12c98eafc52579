"""Imitation (dhim.algo.imitation, dhim-imitate): DAgger from the scripted pronk into the policy
PPO trains, on the real env at a few worlds. The checkpoint is the training format (play and
evaluate load it, train.py init= fine-tunes it), its actor acts as the student did, init= refuses
what does not fit, and the critic's return targets follow PPO's rule."""

from __future__ import annotations

import copy
import math

import pytest
import torch
from omegaconf import OmegaConf

from dhim.config import compose
from dhim.utils.config import ConfigError

TINY_PPO = ["device=cpu", "algo.num_steps_per_env=8", "estimator.num_mini_batches=2", "algo.algorithm.num_mini_batches=2",
            "algo.algorithm.num_learning_epochs=1", "estimator.num_epochs=1"]
TINY_DAGGER = ["device=cpu", "num_envs=4", "terrain=plane", "imitation.rounds=3", "imitation.steps_per_round=40",
               "imitation.beta=[1.0,0.5,0.0]", "imitation.actor_steps=40", "imitation.final_actor_steps=20",
               "imitation.mini_batch_size=64", "imitation.critic_epochs=2", "imitation.save_interval=2",
               "imitation.teacher_pushes_until_liftoff=false", "imitation.teacher_push_hold_steps=2",
               "imitation.teacher_h_offset=0.05", "imitation.teacher_roll_gain=0.3"]


@pytest.fixture(scope="module")
def dagger(tmp_path_factory):
    """A tiny DAgger run (4 worlds, 3 rounds of 40 steps) and its run dir."""
    from dhim.imitate import imitate

    run = tmp_path_factory.mktemp("imitation")
    cfg = compose([*TINY_DAGGER, f"log_dir={run}"], config_name="imitate")
    torch.manual_seed(0)
    runner = imitate(cfg, str(run))
    return runner, run


def test_dagger_fits_the_teachers_actions_and_writes_a_training_checkpoint(dagger):
    from dhim.checkpoint import find_checkpoint, load_checkpoint
    from dhim.config import check_top_level
    from dhim.inference import build_actor

    runner, run = dagger
    hist = runner.history
    assert [h["round"] for h in hist] == [1, 2, 3] and [h["beta"] for h in hist] == [1.0, 0.5, 0.0]
    assert hist[-1]["samples"] == 3 * 4 * 40  # the aggregate keeps every round
    assert [h["actor_steps"] for h in hist] == [40, 40, 60]  # final_actor_steps after the last round only
    assert hist[0]["teacher_share"] == 1.0 and hist[-1]["teacher_share"] == 0.0
    # the closed-loop label error is measured where the student acted: none at beta 1, all steps at beta 0
    assert math.isnan(hist[0]["own_err"]) and hist[-1]["own_err"] > 0 and hist[1]["own_err"] > 0
    # the teacher's push-off steps weigh push_weight in the behaviour loss, the others 1
    w = runner.alg.data["weights"]
    assert set(w.unique().tolist()) == {1.0, runner.icfg.push_weight}
    # the student's mean on the aggregate is far closer to the teacher's labels than an untrained actor's
    alg = runner.alg
    obs, labels = alg.data["obs"].flatten(0, 1), alg.data["labels"].flatten(0, 1)
    fresh = build_actor(compose(["device=cpu"]), runner.env.get_observations(), 12)
    fresh.obs_normalizer.load_state_dict(alg.student.obs_normalizer.state_dict())
    fresh.estimator.load_state_dict(alg.student.estimator.state_dict())
    with torch.no_grad():
        trained_mse = float((alg.student(obs) - labels).square().mean())
        fresh_mse = float((fresh(obs) - labels).square().mean())
    assert trained_mse < 0.3 * fresh_mse, (trained_mse, fresh_mse)
    assert hist[-1]["behavior"] < hist[0]["behavior"]
    # the estimator and the critic were trained with their own losses
    assert {"est_reg", "est_total", "mse_h", "value"} <= set(hist[-1])
    # the training format: model_<k>.pt (every save_interval and the last) + config.yaml, the task's config
    assert sorted(p.name for p in run.glob("model_*.pt")) == ["model_2.pt", "model_3.pt"]
    assert (run / "config.yaml").is_file() and (run / "imitation.yaml").is_file()
    ck = load_checkpoint(find_checkpoint(str(run)))
    check_top_level(OmegaConf.create(ck["config"]))  # a training config: train/play/evaluate take it
    assert "imitation" not in ck["config"] and ck["config"]["estimator"]["variant"] == "dual"
    prov = ck["provenance"]
    assert prov["method"] == "imitation" and prov["teacher"] == "pronk_fwd" and prov["rounds"] == 3
    assert prov["samples_seen"] == 480 and prov["minutes"] > 0 and prov["machine"].startswith("cpu")
    # the std is set small and stored
    assert torch.allclose(ck["actor_state_dict"]["distribution.std_param"], torch.full((12,), 0.05))


def test_the_students_actions_are_the_loaded_policys_after_save_and_load(dagger):
    from dhim.inference import load_policy

    runner, run = dagger
    pol = load_policy(str(run), device="cpu", num_envs=4, terrain="plane")
    obs = runner.env.get_observations()
    student = runner.alg.get_policy()
    student.eval()
    with torch.no_grad():
        expected = student(obs)
    got = pol.act(obs)
    assert torch.allclose(got, expected, atol=1e-6)
    assert pol.iteration == 0  # no PPO iteration yet


def test_the_rounds_report_the_sign_of_the_apex_error(dagger):
    """RoundStats.apex_bias_m is the mean apex - h_cmd of the jumps that landed: a teacher whose push is
    sized for above h_cmd flies above it, one sized below flies below; |bias| <= the apex error. Each
    from fresh worlds (a flight of the one before would land in the other's count)."""
    from dhim.algo.imitation import ScriptedTeacher

    runner, _ = dagger
    kept = runner.teacher
    stats = {}
    try:
        for off in (0.15, -0.15):
            with torch.inference_mode():  # the env's buffers were made under it
                runner.env.reset()
            runner.teacher = ScriptedTeacher(runner.env, "pronk_fwd", adapt=False, h_offset=off)
            stats[off] = runner.measure_teacher(200, print_fn=lambda *a, **k: None)
    finally:
        runner.teacher = kept
    for st in stats.values():
        assert st.jumps_per_20s > 0 and abs(st.apex_bias_m) <= st.apex_err_m + 1e-6, stats
        assert 0.0 <= st.nose_up <= 1.0 - st.landing_success + 1e-6, stats  # nose-up landings are failed ones
    assert stats[0.15].apex_bias_m > 0.05 and stats[-0.15].apex_bias_m < -0.05, stats
    assert all("apex_bias_m" in h and "nose_up" in h for h in runner.history)


def test_evaluate_reads_the_imitation_checkpoint(dagger):
    from dhim.eval.evaluate import EvalSpec, evaluate_checkpoint

    _, run = dagger
    res = evaluate_checkpoint(str(run), EvalSpec(episodes=1, speeds=(0.5,), terrain="plane", device="cpu",
                                                 episode_length_s=0.5))
    assert res["episodes"] == 1 and res["iteration"] == 0


def test_init_fine_tunes_it_as_a_new_run_with_the_policy_held_for_k_iterations(dagger, tmp_path):
    from dhim.checkpoint import find_checkpoint, load_checkpoint
    from dhim.train import train
    from dhim.utils.profile import machine_name

    _, run = dagger
    src = load_checkpoint(find_checkpoint(str(run)))
    out = tmp_path / "ft"
    cfg = compose([f"init={run}", "init_std=0.3", "init_freeze_actor=1", "num_envs=4", "max_iterations=1",
                   "terrain=plane", *TINY_PPO, f"log_dir={out}"])
    runner = train(cfg, str(tmp_path / "hydra"), [f"init={run}", "init_std=0.3", "init_freeze_actor=1"])
    assert runner.current_learning_iteration == 1  # a new run: iteration 0 -> 1, not the imitation's rounds
    ck = torch.load(out / "model_1.pt", weights_only=False)
    actor, critic = ck["actor_state_dict"], ck["critic_state_dict"]
    # held fixed for the 1 iteration: the MLP, the o_t normalizer and the estimator exactly as imitated
    for k, v in src["actor_state_dict"].items():
        if k != "distribution.std_param":
            assert torch.equal(actor[k], v), k
    assert torch.allclose(actor["distribution.std_param"], torch.full((12,), 0.3))
    # ... while the critic learned
    assert any(not torch.equal(critic[k], v) for k, v in src["critic_state_dict"].items() if k.startswith("mlp."))
    prov = ck["provenance"]
    assert prov["method"] == "ppo" and prov["init_provenance"]["method"] == "imitation" and prov["init_std"] == 0.3
    assert prov["machines"] == [machine_name("cpu")] and prov["machines"][0].startswith("cpu: ")
    with pytest.raises(ConfigError, match="init= starts a new run"):
        train(compose([f"resume={out}", f"init={run}"]), str(tmp_path / "h2"), [f"resume={out}", f"init={run}"])


def test_a_fine_tune_with_the_teachers_bc_term_moves_the_actor_toward_its_labels(dagger, tmp_path):
    """bc_coef: the teacher labels every rollout state, PPO's loss adds the behaviour-cloning term, the
    weight follows its schedule, and a heavy term pulls the actor's mean toward the labels of its own
    rollout; bad bc keys fail naming them. init_hold_inputs keeps the estimator and the o_t normalizer
    as loaded."""
    from dhim.checkpoint import find_checkpoint, load_checkpoint
    from dhim.train import train

    _, run = dagger

    def fine_tune(coef: float, name: str, *extra: str):
        ov = [*extra, f"init={run}", "init_std=0.05", f"bc_coef={coef}", "bc_iterations=4", "num_envs=4", "max_iterations=2",
              "algo.algorithm.schedule=fixed", "algo.algorithm.learning_rate=1e-3", "terrain=plane", *TINY_PPO,
              "algo.algorithm.num_learning_epochs=10", f"log_dir={tmp_path / name}"]
        torch.manual_seed(0)
        return train(compose(ov), str(tmp_path / f"h_{name}"), ov)

    def label_mse(runner, actor_sd) -> float:
        """The MSE to the teacher's labels of the last rollout, of the actor with ``actor_sd``."""
        alg = runner.alg
        actor = copy.deepcopy(alg._raw_actor)
        actor.load_state_dict(actor_sd)
        actor.eval()
        obs = alg.storage.observations.flatten(0, 1)
        with torch.no_grad():
            return float((actor(obs) - alg._bc_labels.flatten(0, 1)).square().mean())

    start = load_checkpoint(find_checkpoint(str(run)))["actor_state_dict"]
    with_bc = fine_tune(1000.0, "bc")
    alg = with_bc.alg
    assert with_bc.bc_schedule == (1000.0, 0, 4)
    assert [with_bc.bc_coef_at(i) for i in range(6)] == [1000.0, 750.0, 500.0, 250.0, 0.0, 0.0]
    assert alg.bc_coef == 750.0 and alg.bc_teacher.behaviour == "pronk_fwd"
    # it labels as the imitation's teacher did (TINY_DAGGER: the clock's push, held 2 steps, 0.05 m higher)
    ctrl = alg.bc_teacher.controller
    assert (ctrl.push_until_liftoff, ctrl.push_hold_steps, ctrl.h_offset, ctrl.roll_gain, ctrl.adapt) == (False, 2, 0.05, 0.3, False)
    assert "bc_loss" in with_bc.last_loss and with_bc.last_loss["bc_loss"] > 0
    # the labels are the teacher's pronk: its crouch / push-off, not the zero pose everywhere
    assert alg._bc_labels.abs().amax() > 1.0 and set(alg._bc_weights.unique().tolist()) <= {1.0, 4.0}
    after = with_bc.alg._raw_actor.state_dict()
    assert label_mse(with_bc, after) < 0.7 * label_mse(with_bc, start)
    ck = load_checkpoint(find_checkpoint(str(tmp_path / "bc")))
    assert ck["provenance"]["bc"] == {"bc_coef": 1000.0, "bc_iterations": 4, "bc_teacher": "pronk_fwd",
                                      "bc_push_weight": 4.0}
    without = fine_tune(0.0, "plain", "init_hold_inputs=true")
    assert without.bc_schedule is None and without.alg.bc_teacher is None and "bc_loss" not in without.last_loss
    # init_hold_inputs: the estimator and the o_t normalizer exactly as loaded, while PPO moved the MLP
    held = without.alg._raw_actor.state_dict()
    for k, v in start.items():
        if k.startswith(("estimator.", "obs_normalizer.")):
            assert torch.equal(held[k], v), k
    assert any(not torch.equal(held[k], v) for k, v in start.items() if k.startswith("mlp."))
    assert not any(k.startswith("est_") for k in without.last_loss)  # no estimator update
    assert load_checkpoint(find_checkpoint(str(tmp_path / "plain")))["provenance"]["init_hold_inputs"] is True
    # ... and without it the estimator trains
    assert "est_total" in with_bc.last_loss
    assert any(not torch.equal(after[k], v) for k, v in start.items() if k.startswith("estimator.short_encoder"))
    for ov, needle in (("bc_coef=-1", "bc_coef"), ("bc_teacher=stand", "bc_teacher"), ("bc_iterations=-2", "bc_iterations"),
                       ("bc_push_weight=0", "bc_push_weight")):
        with pytest.raises(ConfigError, match=needle):
            train(compose(["bc_coef=1", ov, "num_envs=4", "terrain=plane", *TINY_PPO]), str(tmp_path / "h3"), [ov])


@pytest.mark.parametrize("edit, needle", [
    (lambda sd: sd.__setitem__("mlp.6.bias", torch.zeros(11)), "the action size"),
    (lambda sd: sd.__setitem__("obs_normalizer._mean", torch.zeros(1, 44)), "the observation layout"),
    (lambda sd: [sd.pop(k) for k in list(sd) if k.startswith("estimator.")], "another model"),
])
def test_init_refuses_a_checkpoint_that_does_not_fit(dagger, tmp_path, edit, needle):
    from dhim.checkpoint import find_checkpoint, load_checkpoint
    from dhim.train import train

    _, run = dagger
    ck = copy.deepcopy(load_checkpoint(find_checkpoint(str(run))))
    edit(ck["actor_state_dict"])
    bad = tmp_path / "bad.pt"
    torch.save(ck, bad)
    cfg = compose([f"init={bad}", "num_envs=4", "max_iterations=1", "terrain=plane", *TINY_PPO,
                   f"log_dir={tmp_path / 'ft'}"])
    with pytest.raises(ConfigError, match=needle) as e:
        train(cfg, str(tmp_path / "hydra"), [f"init={bad}"])
    assert f"init={bad}" in str(e.value)
    assert not list((tmp_path / "ft").glob("model_*.pt"))


def test_the_aggregate_keeps_the_newest_rounds_in_one_buffer(dagger):
    """max_samples holds 3 rounds: after 5 rounds the aggregate is rounds 3-5, each round's steps
    contiguous, and it is written in place (one buffer once it holds 3 rounds, not a copy per round)."""
    import dataclasses

    from rsl_rl.storage import RolloutStorage

    from dhim.algo.imitation import DHDAgger

    runner, _ = dagger
    n, t = 2, 5
    obs = runner.env.get_observations()[:n]
    storage = RolloutStorage("distillation", n, t, obs, [12], "cpu")
    cfg = dataclasses.replace(runner.icfg, max_samples=3 * t * n, rounds=2)
    alg = DHDAgger(runner.alg.student, runner.alg.teacher, storage, runner.alg.critic, cfg)
    ptrs = []
    for r in range(1, 6):
        storage.observations[:] = obs.unsqueeze(0).expand(t, n) * r
        storage.privileged_actions[:] = float(r)
        storage.dones[:] = 0
        alg.weights[:] = float(r)
        assert alg._aggregate() == min(r, 3) * t * n
        labels = alg.data["labels"]
        rounds = [int(labels[i * t, 0, 0]) for i in range(min(r, 3))]
        assert sorted(rounds) == list(range(max(1, r - 2), r + 1))  # the newest three
        for i, k in enumerate(rounds):  # a round's steps stay together, and its obs and weights with it
            assert bool((labels[i * t:(i + 1) * t] == k).all()) and bool((alg.data["weights"][i * t:(i + 1) * t] == k).all())
            assert torch.allclose(alg.data["obs"]["policy"][i * t:(i + 1) * t], obs["policy"].unsqueeze(0).expand(t, n, -1) * k)
        assert alg.rounds_kept == [t] * min(r, 3)
        ptrs.append(alg.data["labels"].data_ptr())
    assert len(set(ptrs[2:])) == 1  # full at 3 rounds: later rounds are written in place
    # an aggregate larger than the memory there is: refused at its first round, naming the keys and the sizes
    huge = DHDAgger(runner.alg.student, runner.alg.teacher, storage, runner.alg.critic,
                    dataclasses.replace(runner.icfg, max_samples=10**13, rounds=10**8))
    with pytest.raises(ConfigError, match=r"imitation: the aggregate needs [0-9.]+ GiB \(1000000000 samples of 4\.[0-9] KiB.*"
                                          r"imitation\.max_samples"):
        huge._aggregate()


def test_the_behaviour_loss_trains_the_estimators_latents_only_when_asked(dagger):
    """imitation.estimator_behavior_lr > 0: the actor fit moves the estimator's latent outputs (h_s, h_l)
    and the layers below them, never its estimates' rows (v, h stay its regression's); off, the actor
    fit leaves the estimator exactly as it was."""
    import dataclasses

    from rsl_rl.storage import RolloutStorage

    from dhim.algo.imitation import DHDAgger

    runner, _ = dagger
    n, t = 4, 8
    obs = runner.env.get_observations()[:n]
    g = torch.Generator().manual_seed(3)
    moved = {}
    for joint in (False, True):
        student = copy.deepcopy(runner.alg._raw_student)
        storage = RolloutStorage("distillation", n, t, obs, [12], "cpu")
        cfg = dataclasses.replace(runner.icfg, estimator_behavior_lr=1e-3 if joint else 0.0, actor_steps=5, mini_batch_size=16)
        alg = DHDAgger(student, runner.alg.teacher, storage, copy.deepcopy(runner.alg.critic), cfg)
        for key in storage.observations.keys():
            x = storage.observations[key]
            x[:] = obs[key].unsqueeze(0) + 0.1 * torch.randn(x.shape, generator=g)
        storage.privileged_actions[:] = torch.randn(storage.privileged_actions.shape, generator=g)
        storage.dones[:] = 0
        before = {k: v.clone() for k, v in student.estimator.state_dict().items()}
        alg._aggregate()
        alg._fit_actor()
        after = student.estimator.state_dict()
        moved[joint] = {k for k in before if not torch.equal(before[k], after[k])}
        if joint:
            est = student.estimator
            for enc, n_est in ((est.short_encoder, 1), (est.long_encoder, 3)):  # dual: v_z | h_s; v_x, v_y, h | h_l
                last = [m for m in enc.modules() if isinstance(m, torch.nn.Linear)][-1]
                name = next(k for k, v in est.named_parameters() if v is last.weight)
                assert torch.equal(before[name][:n_est], last.weight[:n_est])  # the estimates' rows: untouched
                assert not torch.equal(before[name][n_est:], last.weight[n_est:])  # the latents' rows: trained
    assert moved[False] == set()
    assert any("short_encoder" in k for k in moved[True]) and any("long_encoder" in k for k in moved[True])
    assert not any("target_encoder" in k or "normalizer" in k for k in moved[True])
    plain = copy.deepcopy(runner.alg._raw_student)  # a student without an estimator (estimator=none)
    plain.estimator = None
    with pytest.raises(ConfigError, match="imitation.estimator_behavior_lr"):
        DHDAgger(plain, runner.alg.teacher, RolloutStorage("distillation", n, t, obs, [12], "cpu"), runner.alg.critic,
                 dataclasses.replace(runner.icfg, estimator_behavior_lr=1e-4))


def test_the_critics_targets_follow_ppos_rule():
    """GAE by hand on 3 steps: a time-out bootstraps with γ·V(s), a termination does not."""
    from dhim.algo.imitation import gae_returns

    g, lam = 0.9, 0.5
    rewards = torch.tensor([[1.0], [2.0], [3.0]])
    values = torch.tensor([[0.5], [1.0], [2.0]])
    last = torch.tensor([4.0])
    for done_at, time_out in ((None, False), (1, False), (1, True)):
        dones = torch.zeros(3, 1)
        tos = torch.zeros(3, 1, dtype=torch.bool)
        if done_at is not None:
            dones[done_at] = 1.0
            tos[done_at] = time_out
        r = rewards + g * values * tos.float()
        adv, exp = torch.zeros(1), torch.zeros(3, 1)
        for t in (2, 1, 0):
            nxt = last if t == 2 else values[t + 1]
            nd = 1.0 - dones[t]
            delta = r[t] + nd * g * nxt - values[t]
            adv = delta + nd * g * lam * adv
            exp[t] = adv + values[t]
        got = gae_returns(rewards, dones, tos, values, last, g, lam)
        assert torch.allclose(got, exp)
    # by hand, no done: delta_2 = 3 + 0.9*4 - 2 = 4.6, return_2 = 6.6
    assert torch.isclose(gae_returns(rewards, torch.zeros(3, 1), torch.zeros(3, 1, dtype=torch.bool), values, last,
                                     g, lam)[2], torch.tensor([6.6])).all()


def test_bad_imitation_keys_fail_naming_them():
    from dhim.imitate import split_config

    for ov, needle in (("imitation.teacher=stand", "imitation.teacher"), ("imitation.beta=[1.5]", "imitation.beta"),
                       ("imitation.student_std=0", "imitation.student_std"),
                       ("imitation.final_actor_steps=-1", "imitation.final_actor_steps"),
                       ("imitation.teacher_push_hold_steps=11", "imitation.teacher_push_hold_steps"),
                       ("imitation.teacher_h_offset=0.5", "imitation.teacher_h_offset"),
                       ("imitation.teacher_roll_gain=-0.5", "imitation.teacher_roll_gain"),
                       ("imitation.teacher_ramp_from=1.0", "imitation.teacher_ramp_from"),
                       ("imitation.teacher_h_offset_per_mps=0.6", "imitation.teacher_h_offset_per_mps"),
                       ("imitation.estimator_behavior_lr=-1e-4", "imitation.estimator_behavior_lr")):
        with pytest.raises(ConfigError, match=needle.replace(".", r"\.")):
            split_config(compose([ov], config_name="imitate"))


def test_the_collections_worlds_fit_the_aggregate():
    """num_envs=auto is 64 on the CPU and, on a GPU, as many worlds as leave the aggregate five rounds (not
    train.py's 4096, whose one round would be more than max_samples: DAgger on the last round alone); an
    explicit num_envs whose round does not fit is refused naming the keys."""
    from dhim.algo.imitation_config import ImitationCfg
    from dhim.imitate import GPU_MIN_ROUNDS_KEPT, imitation_num_envs

    cfg = ImitationCfg()
    assert imitation_num_envs("auto", "cpu", cfg) == 64
    n = imitation_num_envs("auto", "cuda:0", cfg)
    assert n == 500 and GPU_MIN_ROUNDS_KEPT * n * cfg.steps_per_round <= cfg.max_samples < 4096 * cfg.steps_per_round
    assert imitation_num_envs(None, "cuda", ImitationCfg(max_samples=100_000_000)) == 4096
    assert imitation_num_envs(2500, "cuda", cfg) == 2500  # one round fits: the user's choice
    with pytest.raises(ConfigError, match=r"num_envs=4096 x imitation\.steps_per_round=400 .*imitation\.max_samples"):
        imitation_num_envs(4096, "cuda", cfg)
    assert imitation_num_envs(4096, "cuda", ImitationCfg(teacher_only=True)) == 4096  # nothing is aggregated


def test_the_shipped_checkpoint_is_the_documented_imitation_and_fine_tune():
    """checkpoints/lunar_pronk_dual.pt is what checkpoints/README.md says made it: the imitation
    `python scripts/imitate.py device=cuda imitation.rounds=30 imitation.teacher_ramps=true
    "imitation.vx_range_mps=[0.0,0.7]" imitation.teacher_ramp_from=0.9` (every other imitation key its
    provenance records is the default, its worlds num_envs=auto's on a GPU), then `train.py init=<it>
    init_freeze_actor=20 init_hold_inputs=true bc_coef=10 algo.algorithm.learning_rate=1e-5
    algo.algorithm.schedule=fixed algo.algorithm.entropy_coef=0.0 num_envs=4096`, 100 iterations, on a card."""
    import dataclasses
    from pathlib import Path

    from dhim.algo.imitation_config import ImitationCfg
    from dhim.checkpoint import load_checkpoint
    from dhim.imitate import imitation_num_envs

    ck = load_checkpoint(str(Path(__file__).resolve().parents[1] / "checkpoints" / "lunar_pronk_dual.pt"))
    prov = ck["provenance"]
    # the fine-tune
    assert prov["method"] == "ppo" and prov["init_iteration"] == 0 and int(ck["iter"]) == 100
    assert (prov["init_freeze_actor"], prov["init_hold_inputs"], prov["init_std"]) == (20, True, None)
    assert prov["bc"] == {"bc_coef": 10, "bc_iterations": 0, "bc_teacher": "pronk_fwd", "bc_push_weight": 4.0}
    algo = ck["config"]["algo"]["algorithm"]
    assert (algo["learning_rate"], algo["schedule"], algo["entropy_coef"]) == (1e-5, "fixed", 0.0)
    assert ck["config"]["num_envs"] == 4096
    # the imitation it started from
    imit = prov["init_provenance"]
    assert imit["method"] == "imitation" and imit["machine"].startswith("NVIDIA")  # device=cuda
    shipped_keys = {"rounds": 30, "teacher_ramps": True, "teacher_ramp_from": 0.9, "vx_range_mps": [0.0, 0.7]}
    # keys added after the checkpoint was made: the behaviour it was made with, when it did not have them
    added_since = {"teacher_h_offset_per_mps": 0.0, "teacher_flight_level_gain": 0.0}
    made = {**added_since, **imit["imitation"]}
    defaults = {**dataclasses.asdict(ImitationCfg()), **shipped_keys}
    differ = {k: (made[k], defaults[k]) for k in defaults if k not in ("save_interval", "teacher_only") and made[k] != defaults[k]}
    assert not differ, f"the shipped checkpoint's imitation keys (made, default) that differ: {differ}"
    assert imit["num_envs"] == imitation_num_envs("auto", "cuda", ImitationCfg(**shipped_keys)) == 500
    # a fine-tune of it (train.py init=checkpoints/lunar_pronk_dual.pt bc_coef=...) is held to those labels
    from dhim.algo.imitation_config import imitation_keys_of, teacher_options_of
    labels = teacher_options_of(imitation_keys_of(prov))
    assert (labels["ramp"], labels["ramp_from"], labels["h_offset"], labels["push_hold_steps"]) == (True, 0.9, 0.07, 6)


def test_the_teachers_label_options_are_one_table_for_the_imitation_and_a_fine_tunes_labels():
    """ImitationCfg.teacher_options() and teacher_options_of(a checkpoint's imitation keys) give
    ScriptedController's own keywords; a key the checkpoint lacks labels as before it existed."""
    import inspect

    from dhim.algo.imitation_config import TEACHER_OPTION_KEYS, ImitationCfg, teacher_options_of
    from dhim.envs.scripted import ScriptedController

    params = inspect.signature(ScriptedController).parameters
    assert set(TEACHER_OPTION_KEYS) <= set(params)
    cfg = ImitationCfg(teacher_push_hold_steps=3, teacher_h_offset=0.1, teacher_roll_gain=0.5)
    assert cfg.teacher_options() == {"push_until_liftoff": True, "push_hold_steps": 3, "h_offset": 0.1, "roll_gain": 0.5,
                                     "ramp": False, "ramp_from": 0.5, "h_offset_per_mps": 0.0, "flight_level_gain": 0.0}
    # a fine-tune of that imitation labels as it did (its provenance keeps dataclasses.asdict(cfg))
    import dataclasses
    assert teacher_options_of(dataclasses.asdict(cfg)) == cfg.teacher_options()
    # a run not started from an imitation, or a key added after its checkpoint: the behaviour before it
    assert teacher_options_of({}) == {"push_until_liftoff": True, "push_hold_steps": 0, "h_offset": 0.0, "roll_gain": 0.0,
                                      "ramp": False, "ramp_from": 0.5, "h_offset_per_mps": 0.0, "flight_level_gain": 0.0}
    old = teacher_options_of({"teacher_pushes_until_liftoff": False, "teacher_push_hold_steps": 6})
    assert old == {"push_until_liftoff": False, "push_hold_steps": 6, "h_offset": 0.0, "roll_gain": 0.0, "ramp": False,
                   "ramp_from": 0.5, "h_offset_per_mps": 0.0, "flight_level_gain": 0.0}
    assert all(type(v) is type(params[k].default) for k, v in old.items())
    # a fine-tune's labels come from the imitation down its init= chain (a fine-tune of a fine-tune too)
    from dhim.algo.imitation_config import imitation_keys_of
    keys = dataclasses.asdict(cfg)
    imitation = {"method": "imitation", "imitation": keys}
    ft = {"method": "ppo", "init_provenance": imitation}
    assert imitation_keys_of(imitation) == imitation_keys_of(ft) == keys
    assert imitation_keys_of({"method": "ppo", "init_provenance": ft}) == keys
    assert imitation_keys_of({"method": "ppo"}) == imitation_keys_of(None) == {}


# ------------------------------------------------------------------ the teacher
def _teacher_env(num_envs: int, *overrides: str):
    from dhim.config import build_env_cfg
    from dhim.envs.lunar_pronk import LunarPronkEnv

    cfg = compose(["terrain=plane", "device=cpu", "sim2real=none", "task.obs.noise.enabled=false",
                   "task.commands.vx_range_mps=[0.4,0.4]", "task.commands.h_cmd_range_m=[0.575,0.575]",
                   "task.spawn.air_fraction=0.0", "task.spawn.xy_noise_m=0.0", *overrides])
    return LunarPronkEnv(build_env_cfg(cfg, num_envs=num_envs), device="cpu", episode_extras="accumulate")


def _standing_teacher(**kw):
    """A pronk_fwd controller in 2 worlds of A1s standing on the plane (settled from the spawn)."""
    from dhim.envs.scripted import ScriptedController

    env = _teacher_env(2, "task.spawn.random_yaw=false")
    for _ in range(40):  # settle from the spawn's clearance onto the feet
        env.step(torch.zeros(2, 12))
    ctrl = ScriptedController(env, ["pronk_fwd", "pronk_fwd"], **kw)
    ctrl.reset(torch.ones(2, dtype=torch.bool))
    assert env.foot_contact.any(-1).all()  # standing
    return ctrl


def test_a_teacher_that_missed_its_jump_crouches_and_pushes_again():
    """Still on the ground RETRY_STEPS after the push-off: the cycle restarts (a crouch), where the
    teacher used to hold the nominal pose for ever (DAgger then taught the student to stand)."""
    from dhim.envs.scripted import RETRY_STEPS

    ctrl = _standing_teacher()
    after_push = ctrl.crouch_steps + ctrl.extend_steps
    ctrl.since_touchdown[:] = torch.tensor([after_push + RETRY_STEPS, after_push + RETRY_STEPS - 1])
    a = ctrl()
    assert ctrl.since_touchdown.tolist() == [0, after_push + RETRY_STEPS]
    crouch = (ctrl.push[0] / 0.6).clamp(max=1.0) * ctrl.crouch
    assert torch.allclose(a[0], crouch, atol=0.05)  # (+ the stance's roll damper, ~0 when standing still)
    assert a[1].abs().max() < 0.2  # the other world holds the nominal pose (the retry is not due yet)


def test_a_teacher_that_pushes_until_liftoff_goes_on_pushing_on_the_ground():
    """With push_until_liftoff, a world still on the ground after the push-off's steps is told to push
    (the extension, a push-off step of the loss's weight) until the retry; without, to hold the
    nominal pose."""
    from dhim.envs.scripted import RETRY_STEPS

    for until_liftoff in (False, True):
        ctrl = _standing_teacher(push_until_liftoff=until_liftoff)
        after_push = ctrl.crouch_steps + ctrl.extend_steps
        ctrl.since_touchdown[:] = torch.tensor([after_push, after_push + RETRY_STEPS - 2])
        a = ctrl()
        extend = ctrl.push.clamp(min=0.6).unsqueeze(-1) * ctrl.extend_unit
        if until_liftoff:
            assert ctrl.pushing_now.all()
            hips_calves = [i for i in range(12) if i % 3 != 1]  # the thighs add pronk_fwd's lean
            assert (a - extend)[:, hips_calves].abs().max() < 0.2, (a, extend)  # the extension (+ roll damper)
        else:
            assert not ctrl.pushing_now.any()
            assert a.abs().max() < 0.2  # the nominal pose


def test_a_teacher_that_holds_its_push_labels_the_extension_past_the_push_off():
    """push_hold_steps: the extension (a push-off step) for that many steps past the push-off's
    extend_steps, without the lift-off rule (push_until_liftoff off); then the nominal pose."""
    ctrl = _standing_teacher(push_hold_steps=3)
    after_push = ctrl.crouch_steps + ctrl.extend_steps
    ctrl.since_touchdown[:] = torch.tensor([after_push + 1, after_push + 2])  # the call advances the clock by 1
    a = ctrl()
    assert ctrl.pushing_now.tolist() == [True, False]
    extend = ctrl.push[0].clamp(min=0.6) * ctrl.extend_unit
    hips_calves = [i for i in range(12) if i % 3 != 1]  # the thighs add pronk_fwd's lean
    assert (a[0] - extend)[hips_calves].abs().max() < 0.2
    assert a[1].abs().max() < 0.2  # past the hold: the nominal pose
    with pytest.raises(ValueError, match="push_hold_steps"):
        _standing_teacher(push_hold_steps=11)


def test_a_ramping_teacher_labels_each_step_of_its_cycle_apart():
    """ramp: the crouch deepens step by step from RAMP_FROM of its depth to all of it (without: all of it
    at every step); in the air the held extension shrinks step by step to the nominal pose, on the
    ground it stays the push."""
    from dhim.envs.scripted import RAMP_FROM, ScriptedController

    def depth(ctrl, k, pose):  # the label at clock k, projected on pose (the call advances the clock by 1)
        ctrl.since_touchdown[:] = k - 1
        a = ctrl()
        cols = [i for i in range(12) if i % 3 != 1] if pose is not ctrl.crouch else list(range(12))
        return float((a[0, cols] * pose[cols]).sum() / pose[cols].square().sum())

    ramp, const = _standing_teacher(ramp=True, push_hold_steps=3), _standing_teacher()
    deep = _standing_teacher(ramp=True, push_hold_steps=3, ramp_from=0.8)  # imitation.teacher_ramp_from
    n = ramp.crouch_steps
    for k in range(n):
        full = float((ramp.push[0] / 0.6).clamp(max=1.0))
        assert depth(ramp, k, ramp.crouch) == pytest.approx(full * (RAMP_FROM + (1 - RAMP_FROM) * (k + 1) / n), abs=0.03)
        assert depth(deep, k, deep.crouch) == pytest.approx(full * (0.8 + 0.2 * (k + 1) / n), abs=0.03)
        assert depth(const, k, const.crouch) == pytest.approx(full, abs=0.03)
    after_push = ramp.crouch_steps + ramp.extend_steps
    extend = ramp.push[0].clamp(min=0.6) * ramp.extend_unit  # thighs left out below: pronk_fwd's lean
    assert depth(ramp, after_push + 1, extend) == pytest.approx(1.0, abs=0.05)  # on the ground: the push
    env = _teacher_env(2, "task.spawn.random_yaw=false", "task.spawn.air_fraction=1.0")
    air = ScriptedController(env, ["pronk_fwd", "pronk_fwd"], ramp=True, push_hold_steps=3, push_until_liftoff=False)
    air.reset(torch.ones(2, dtype=torch.bool))
    assert not env.foot_contact.any()  # spawned in the air
    extend = air.push[0].clamp(min=0.6) * air.extend_unit
    shares = [depth(air, after_push + j, extend) for j in range(4)]
    assert shares == pytest.approx([0.75, 0.5, 0.25, 0.0], abs=0.05)
    assert air.pushing_now.tolist() == [False, False]  # past the hold


def test_the_teachers_options_and_the_imitation_keys_share_their_bounds():
    """ScriptedController and ImitationCfg.validate take the same ranges (dhim.envs.scripted_limits): a value
    just inside each is accepted by both, one just outside refused by both, naming the option."""
    from dhim.algo.imitation_config import ImitationCfg
    from dhim.envs.scripted import ScriptedController
    from dhim.envs.scripted_limits import (FLIGHT_LEVEL_GAIN_MAX, H_OFFSET_PER_MPS_RANGE, H_OFFSET_RANGE_M, RAMP_FROM_RANGE,
                                           RETRY_STEPS, ROLL_GAIN_MAX)

    env = _teacher_env(2)
    cases = (("push_hold_steps", "teacher_push_hold_steps", RETRY_STEPS, RETRY_STEPS + 1),
             ("h_offset", "teacher_h_offset", H_OFFSET_RANGE_M[1], H_OFFSET_RANGE_M[1] + 0.01),
             ("h_offset", "teacher_h_offset", H_OFFSET_RANGE_M[0], H_OFFSET_RANGE_M[0] - 0.01),
             ("roll_gain", "teacher_roll_gain", ROLL_GAIN_MAX, ROLL_GAIN_MAX + 0.01),
             ("ramp_from", "teacher_ramp_from", RAMP_FROM_RANGE[1], RAMP_FROM_RANGE[1] + 0.01),
             ("ramp_from", "teacher_ramp_from", RAMP_FROM_RANGE[0], RAMP_FROM_RANGE[0] - 0.01),
             ("h_offset_per_mps", "teacher_h_offset_per_mps", H_OFFSET_PER_MPS_RANGE[1], H_OFFSET_PER_MPS_RANGE[1] + 0.01),
             ("h_offset_per_mps", "teacher_h_offset_per_mps", H_OFFSET_PER_MPS_RANGE[0], H_OFFSET_PER_MPS_RANGE[0] - 0.01),
             ("flight_level_gain", "teacher_flight_level_gain", FLIGHT_LEVEL_GAIN_MAX, FLIGHT_LEVEL_GAIN_MAX + 0.01),
             ("flight_level_gain", "teacher_flight_level_gain", 0.0, -0.01))
    for kw, key, inside, outside in cases:
        ImitationCfg(**{key: inside}).validate()
        assert getattr(ScriptedController(env, ["pronk_fwd"] * 2, **{kw: inside}), kw) == inside
        with pytest.raises(ConfigError, match=f"imitation.{key}"):
            ImitationCfg(**{key: outside}).validate()
        with pytest.raises(ValueError, match=kw):
            ScriptedController(env, ["pronk_fwd"] * 2, **{kw: outside})


def test_a_teacher_with_a_height_offset_pushes_harder_and_flies_higher():
    """h_offset: the push-off is sized for h_cmd + h_offset (at the start and after a reset), and the
    pronk it drives flies higher than the one for h_cmd (the same worlds, one cycle each)."""
    from dhim.envs.scripted import push_for_h_cmd

    apex = {}
    for off in (0.0, 0.15):
        ctrl = _standing_teacher(h_offset=off)
        env = ctrl.env
        assert torch.allclose(ctrl.push, push_for_h_cmd(env.h_cmd + off))
        ctrl.reset(torch.tensor([True, False]))
        assert torch.allclose(ctrl.push, push_for_h_cmd(env.h_cmd + off))
        top = torch.zeros(2)
        for _ in range(100):  # the stand (0.5 s), a crouch, the push and the flight
            env.step(ctrl())
            top = torch.maximum(top, env.base_pos[:, 2])
        apex[off] = top
    assert (apex[0.15] > apex[0.0] + 0.05).all(), apex


def test_a_teacher_with_a_per_speed_offset_sizes_its_push_for_the_commanded_speed():
    """h_offset_per_mps: the push-off is sized for h_cmd + h_offset + h_offset_per_mps * |v_x^cmd| (at a
    reset), and, adapting, a landing at that apex leaves the push as it was while one at h_cmd raises it."""
    from dhim.envs.scripted import push_for_h_cmd

    ctrl = _standing_teacher(h_offset=0.02, h_offset_per_mps=0.25)
    env = ctrl.env
    env.h_cmd[:] = 0.5
    env.vx_cmd[:] = torch.tensor([0.0, -0.6])  # the offset follows the speed, either way
    ctrl.reset(torch.ones(2, dtype=torch.bool))
    target = torch.tensor([0.52, 0.52 + 0.25 * 0.6])
    assert torch.allclose(ctrl.push, push_for_h_cmd(target))
    assert ctrl.push[1] > ctrl.push[0] + 0.05
    before = ctrl.push.clone()
    env.jump_state.apex[:] = torch.tensor([0.52, 0.5])  # world 0 landed at its target, world 1 at h_cmd (too low for it)
    env.last_jump_ended = torch.ones(2, dtype=torch.bool)
    ctrl()
    assert ctrl.push[0] == pytest.approx(float(before[0]), abs=1e-6)
    assert ctrl.push[1] > before[1] + 1e-3


def test_a_teacher_with_a_roll_gain_shortens_the_legs_of_the_side_that_is_down():
    """roll_gain: travelling, in stance, the legs of the side the trunk rolls down to shorten (toward the
    crouch) by roll_gain per rad of roll and the other side's lengthen; in the flight, nothing changes."""
    import dhim.envs.scripted as scripted

    acts = {}
    for gain in (0.0, 0.8):
        ctrl = _standing_teacher(roll_gain=gain)
        env = ctrl.env
        ctrl.since_touchdown[:] = torch.tensor([2, ctrl.crouch_steps + ctrl.extend_steps + 2])  # crouch; past the push
        env.roll = torch.tensor([0.2, 0.2])  # the right side down (roll about the forward axis)
        acts[gain] = ctrl()
    d = acts[0.8] - acts[0.0]
    lengthen = torch.tensor(scripted._EXTEND) - torch.tensor(scripted._CROUCH)  # hip, thigh, calf
    expected = -0.8 * 0.2 * lengthen / ctrl.env.cfg.action_scale
    for leg, side in enumerate((1, -1, 1, -1)):  # FR, FL, RR, RL: right +1
        assert torch.allclose(d[0, 3 * leg: 3 * leg + 3], side * expected, atol=1e-5), (leg, d[0])
    assert d[1].abs().max() < 1e-6  # not in stance: no change
    with pytest.raises(ValueError, match="roll_gain"):
        _standing_teacher(roll_gain=-0.1)


def test_a_teacher_with_a_flight_level_gain_meets_the_ground_as_under_a_level_trunk():
    """flight_level_gain: airborne and coming down, the thighs turn by -g x pitch and the legs lengthen at the
    front (right) and shorten at the rear (left) by -g x the hips' height change of the pitch (roll); going
    up, or in stance, nothing changes; both pronks do it."""
    import dhim.envs.scripted as scripted
    from dhim.envs.scripted import ScriptedController

    env = _teacher_env(2, "task.spawn.random_yaw=false", "task.spawn.air_fraction=1.0")
    assert not env.foot_contact.any()  # spawned in the air
    pitch, roll = torch.tensor([-0.2, -0.2]), torch.tensor([0.1, 0.1])  # nose up, the right side down
    acts = {}
    for behaviour in ("pronk", "pronk_fwd"):
        for gain in (0.0, 0.7):
            ctrl = ScriptedController(env, [behaviour] * 2, flight_level_gain=gain)
            ctrl.reset(torch.ones(2, dtype=torch.bool))
            ctrl.since_touchdown[:] = 30  # in the flight, past the push
            env.pitch, env.roll = pitch.clone(), roll.clone()
            env.v_z = torch.tensor([-0.5, 0.5])  # world 0 coming down, world 1 going up
            acts[behaviour, gain] = ctrl()
        d = acts[behaviour, 0.7] - acts[behaviour, 0.0]
        lengthen = (torch.tensor(scripted._EXTEND) - torch.tensor(scripted._CROUCH)) / env.cfg.action_scale
        for leg, (front, right) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):  # FR, FL, RR, RL
            along = -0.7 * (scripted.FLIGHT_PITCH_LEN * -0.2 * front + scripted.FLIGHT_ROLL_LEN * 0.1 * right)
            expected = along * lengthen + torch.tensor([0.0, -0.7 * -0.2 / env.cfg.action_scale, 0.0])
            assert torch.allclose(d[0, 3 * leg: 3 * leg + 3], expected, atol=1e-5), (behaviour, leg, d[0])
        assert d[1].abs().max() < 1e-6  # going up: no change
    stand = _standing_teacher(flight_level_gain=0.7)
    stand.env.pitch = pitch.clone()
    stand.env.v_z = torch.tensor([-0.5, -0.5])
    base = _standing_teacher()
    base.env.pitch = pitch.clone()
    assert torch.allclose(stand(), base(), atol=1e-5)  # in stance (on the ground): as without


def test_pronk_fwd_travels_along_its_heading_whatever_its_yaw():
    """The cycle speed that corrects the lean is measured along the heading: with the task's random
    yaw the travelling pronk goes at v_x^cmd in the direction it faces (it measured world x before)."""
    from dhim.envs.math_utils import heading
    from dhim.envs.scripted import ScriptedController

    env = _teacher_env(4, "task.spawn.random_yaw=true", "seed=3")
    ctrl = ScriptedController(env, ["pronk_fwd"] * 4)
    ctrl.reset(torch.ones(4, dtype=torch.bool))
    yaw0 = heading(env.base_quat).clone()
    assert (yaw0.sin().abs() > 0.3).sum() >= 2  # some worlds face well away from world x
    xy0 = env.base_pos[:, :2].clone()
    steps = 400
    with torch.inference_mode():
        for _ in range(steps):
            _, _, dones, _ = env.step(ctrl())
            assert not dones.any()
    d = env.base_pos[:, :2] - xy0
    along = (d * torch.stack([yaw0.cos(), yaw0.sin()], -1)).sum(-1) / (steps * env.dt)
    assert ((along - 0.4).abs() < 0.15).all(), along  # the standing start included, as the grid's speed test

# dhim: top-level Hydra config. Every key here and in the groups can be overridden on the
# command line, e.g.  python scripts/train.py num_envs=2048 estimator=long_only sim2real=dr
# A misspelled key or option fails at once with its name.
defaults:
  - task: lunar_pronk        # the environment (configs/task/)
  - terrain: curriculum      # plane | curriculum | random-level scenes: mare_plains, uneven_ground, hilly, crater
  - reward: phase            # phase (the paper's gated reward) | no_phase (ablation)
  - sim2real: dr_pd          # none | dr | pd | dr_pd (paper Table II)
  - estimator: dual          # dual | short_only | long_only | none (paper Table I)
  - algo: ppo                # rsl-rl runner dict (PPO + estimator training)
  - override hydra/job_logging: stdout  # no <run dir>/train.log (it stayed empty: dhim logs by print)
  - _self_

num_envs: auto        # auto: 4096 on a GPU; 16 on the CPU (with a warning)
max_iterations: 1500  # PPO iterations of this run (the paper trains 6000)
seed: 1
device: auto          # auto | cpu | cuda | cuda:N
resume: null          # a run dir or a model_*.pt to continue from (same config)
init: null            # a run dir or a model_*.pt to start a NEW run from: its actor, estimator, normalizers
                      #  and critic (e.g. dhim-imitate's); fresh optimizers, lr schedule and iteration 0
init_std: null        # with init: the action std to start from (null: the checkpoint's)
init_freeze_actor: 0  # with init: hold the policy fixed for this many iterations while the critic settles
init_hold_inputs: false  # true: the estimator and the actor's o_t normalizer stay as loaded (no update, no
                      #  statistics): PPO trains the MLP on the latent it was fit on (fine-tunes of an imitation)
bc_coef: 0.0          # > 0: a scripted teacher labels every rollout state and PPO's loss adds bc_coef x the
                      #  actor mean's MSE to its labels (keeps a fine-tuned imitation from being unlearned)
bc_iterations: 0      # the weight decays linearly to 0 over this many iterations after the actor's release (0: constant)
bc_teacher: pronk_fwd # the teacher: pronk | pronk_fwd (dhim.envs.scripted)
bc_push_weight: 4.0   # the weight of the teacher's push-off steps in that loss (as imitation.push_weight)
save_interval: 50     # checkpoint every N iterations (and at the end)
log_dir: null         # the run dir (null: runs/<date>_..., or the resumed run's)
time_limit_min: null  # stop (with a checkpoint) after this many minutes of training; resume= continues
allow_unfixed_hfield: false  # train on a heightfield even when dhim's mujoco-warp fix is refused (dhim/sim/mjw_fixes.py)

# The run dir: log_dir if set; else a new runs/<date>_<estimator>_<reward>_<sim2real>/, or, with
# resume=<run dir>, that run's own dir (dhim.config.run_dir). .hydra/ (the command line of the run) is written for a new
# run only: a resume leaves the continued run's as it was. No train.log (hydra/job_logging above):
# the progress lines go to stdout, the metrics to TensorBoard. A command refused before training
# leaves no run dir behind (dhim/cli/train.py).
hydra:
  run:
    dir: ${dhim.run_dir:${resume},${log_dir},runs/${now:%Y-%m-%d_%H-%M-%S}_${hydra:runtime.choices.estimator}_${hydra:runtime.choices.reward}_${hydra:runtime.choices.sim2real}}
  output_subdir: ${dhim.output_subdir:${resume}}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra:runtime.choices.estimator}_${hydra:runtime.choices.reward}_${hydra:runtime.choices.sim2real}_${hydra:runtime.choices.terrain}_seed${seed}
  job:
    chdir: false

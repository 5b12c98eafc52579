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
save_interval: 50     # checkpoint every N iterations (and at the end)
log_dir: null         # null: the Hydra run dir
time_limit_min: null  # stop (with a checkpoint) after this many minutes of training; resume= continues
allow_unfixed_hfield: false  # train on a heightfield even when dhim's mujoco-warp fix is refused (dhim/sim/mjw_fixes.py)

hydra:
  run:
    dir: runs/${now:%Y-%m-%d_%H-%M-%S}_${hydra:runtime.choices.estimator}_${hydra:runtime.choices.reward}_${hydra:runtime.choices.sim2real}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra:runtime.choices.estimator}_${hydra:runtime.choices.reward}_${hydra:runtime.choices.sim2real}_${hydra:runtime.choices.terrain}_seed${seed}
  job:
    chdir: false

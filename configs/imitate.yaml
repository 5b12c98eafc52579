# dhim-imitate (scripts/imitate.py): the training config (config.yaml: task, terrain, reward,
# sim2real, estimator, algo: what the policy is for, saved as its checkpoint's config) plus the
# imitation group (how the teacher's rollouts are collected and the student trained).
#   python scripts/imitate.py                                # DAgger from pronk_fwd, CPU: 64 worlds
#   python scripts/imitate.py device=cuda imitation.rounds=30  # a GPU: num_envs=auto is 500 worlds (below); the shipped one
#   python scripts/imitate.py imitation.teacher_only=true    # the teacher's table, nothing written
defaults:
  - config
  - imitation: dagger
  - _self_

num_envs: auto        # auto: 64 on the CPU; on a GPU the most worlds (<= 4096) whose rounds the aggregate keeps
                      #  5 of: imitation.max_samples / (5 x steps_per_round), 500 with the defaults

hydra:
  run:
    dir: ${dhim.run_dir:null,${log_dir},runs/${now:%Y-%m-%d_%H-%M-%S}_imitation_${imitation.teacher}_${hydra:runtime.choices.estimator}}
  output_subdir: .hydra
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_imitation_${imitation.teacher}_${hydra:runtime.choices.estimator}_seed${seed}

# dhim-imitate (scripts/imitate.py): the training config (config.yaml: task, terrain, reward,
# sim2real, estimator, algo: what the policy is for, saved as its checkpoint's config) plus the
# imitation group (how the teacher's rollouts are collected and the student trained).
#   python scripts/imitate.py                                # DAgger from pronk_fwd, CPU: 64 worlds
#   python scripts/imitate.py imitation.rounds=8 num_envs=4096 device=cuda
#   python scripts/imitate.py imitation.teacher_only=true    # the teacher's table, nothing written
defaults:
  - config
  - imitation: dagger
  - _self_

num_envs: auto        # auto: 4096 on a GPU; 64 on the CPU (imitation's CPU default)

hydra:
  run:
    dir: ${dhim.run_dir:null,${log_dir},runs/${now:%Y-%m-%d_%H-%M-%S}_imitation_${imitation.teacher}_${hydra:runtime.choices.estimator}}
  output_subdir: .hydra
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_imitation_${imitation.teacher}_${hydra:runtime.choices.estimator}_seed${seed}

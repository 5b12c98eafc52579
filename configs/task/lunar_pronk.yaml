# lunar_pronk (SPEC §4): the A1 pronking under lunar gravity. Its values are the defaults of
# dhim.envs.config.EnvCfg (the schema, where each is justified), put here by the defaults list
# below (dhim.config.register_schemas); this file holds only what differs from them: nothing.
# Terrain, reward and sim2real come from their own groups; num_envs and seed from the top.
# Any key is overridable: python scripts/train.py task.sim.kp=30 task.spawn.air_fraction=0
defaults:
  - /schema/task@_here_
  - _self_

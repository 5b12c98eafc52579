# DAgger from the scripted pronk (dhim.algo.imitation): the defaults of
# dhim.algo.imitation_config.ImitationCfg (the schema); this file holds only what differs (nothing).
defaults:
  - /schema/imitation@_here_
  - _self_

# Ablation: no estimator, plain PPO on o_t. apply_estimator_cfg makes the actor rsl-rl's
# MLPModel; DHPPO then behaves as rsl-rl's PPO. The other EstimatorCfg fields are unused.
variant: none

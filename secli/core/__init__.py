"""The pure-JAX core: no files, YAML, rich or matplotlib.

Networks (`nets`), the Gaussian density (`gaussian`), skills and rollouts (`skillset`),
posteriors (`posterior`), the evaluation protocol (`evaluate`), the figure sampler (`figures`),
splitting work over devices (`sharding`), PPO (`ppo`), downstream tasks (`tasks`) and the
hierarchical agents over them (`hier`), and RIG's VAE (`vae`).
"""

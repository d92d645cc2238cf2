# Skillset Empowerment on four_rooms_pnp, sized for a laptop-class CPU: 25 minutes of training
# measured on a 2-core machine (56 ms per update; 28 at the slowest 62 ms seen), 9.39 / 8.49 /
# 8.90 nats on seeds 0 / 1 / 2 (docs/results.md).
#
#   secli run pipelines/four_rooms_pnp.yaml
#
# The same networks as four_rooms_pnp_quick.yaml, trained 5.4 times longer, the actors' rates
# cosine-decayed over the run (`actor_lr_decay: updates`, the default); the paper-scale sizes are
# pipelines/four_rooms_pnp_accelerator.yaml.

name: four_rooms_pnp
seed: 0

env:
  id: four_rooms_pnp
  horizon: 5                    # n (paper appendix D)

method:
  id: skillset_empowerment
  skill_dim: 4                  # d (our choice; the paper's QR figures use d = 4)
  policy_hidden: [32]           # f_pi hidden widths (the paper gives no size)
  batch: 64                     # B skills per candidate per update

train:
  updates: 27000                # 25 minutes measured on 2 cores (56 ms per update)
  checkpoint_every: 3000
  keep: 3
  log_every: 100

eval:
  samples: 8192
  repeats: 5

stages: [train, eval]

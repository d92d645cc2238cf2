# Skillset Empowerment on qr_pnp (sized for a 2-core CPU).
#
#   secli run pipelines/qr_pnp_quick.yaml
#
# Keys left out take their defaults (secli/config.py); docs/decisions.md explains each choice the
# paper leaves open.  Not yet benchmarked on this domain: see README "Results".

name: qr_pnp_quick
seed: 0

env:
  id: qr_pnp
  horizon: 5                    # n (paper appendix D)

method:
  id: skillset_empowerment
  skill_dim: 4                  # d (our choice; the paper's QR figures use d = 4)
  policy_hidden: [4]           # f_pi hidden widths (the paper gives no size)
  posterior: candidate          # the paper's candidate posteriors; `current` is the eq. 7 ablation
  batch: 64                     # B skills per candidate per update
  policy_init_scale: 3.0        # initial actions must cross the +-1/3 move thresholds
  policy_skill_gain: 10.0       # z is 4 of 436 inputs: weight it like the pixels at init (docs/decisions.md)
  posterior_hidden: [64]        # 432-pixel input; one hidden layer

train:
  updates: 2000
  checkpoint_every: 200
  keep: 3
  log_every: 100

eval:
  samples: 65536                # 432-pixel s_n: with 8192 the fresh posterior read ~0.9 nats low (docs/decisions.md)
  repeats: 5

stages: [train, eval]

# RIG baseline (Nair et al. 2018, as the paper uses it in appendix F) on qr_nav, CPU size.
#
#   secli run pipelines/rig_qr_nav_quick.yaml
#
# A VAE is fitted at init to reachable observations the environment generates (every cell equally
# likely, fresh QR backgrounds); then GCRL in its latent space: goals from the VAE prior, reward
# log N(z_g; mu_enc(s_n), sigma_g^2) - log N(z_g; 0, I) (secli/algos/rig.py).

name: rig_qr_nav_quick
seed: 0

env:
  id: qr_nav                    # 12x12x3 image, QR background redrawn every step
  horizon: 5                    # n (paper appendix D)

method:
  id: rig
  skill_dim: 4                  # VAE latent (goal) dimension, as d of the Skillset Empowerment pipeline
  policy_hidden: [16]           # f_pi's MLP over (keypoints, goal), as the Skillset Empowerment pipeline
  net: keypoint                 # image networks, as the Skillset Empowerment pipeline
  keypoint_maps: 2              # the policy's keypoints, as the Skillset Empowerment pipeline
  policy_init_scale: 3.0        # initial policy, as the Skillset Empowerment pipeline
  sigma0: 0.1                   # fixed action noise std (PPO does not learn it)
  goal_std: 0.2                 # sigma_g of the latent goal posterior (prior N(0, 1) per dim)
  vae_hidden: [64]              # VAE encoder/decoder hidden widths; with net: keypoint the encoder
                                # reads keypoints (posterior_keypoint_maps = 8), as the posteriors
  vae_samples: 20000            # reachable observations in the VAE dataset
  vae_steps: 5000               # VAE Adam steps at init (batch 256)
  batch: 64                     # skills per update (PPO's parallel episodes)
  policy_lr: 3.0e-4             # PPO Adam rate of policy and value MLPs

train:
  updates: 30000                # about 17 minutes on 2 cores (995 s measured)
  checkpoint_every: 3000
  keep: 3
  log_every: 100

eval:
  samples: 16384                # keypoint evaluation posterior, as every QR pipeline
  repeats: 5

stages: [train, eval]

# The CoachGAN tennis expert (coachgan_sb3.coachgan.tennis.expert.train_expert reads this entry),
# in rl-baselines3-zoo's format:
#   python -m coachgan_sb3.zoo train --algo ppo --env Tennis2D-v0
# Pose control (the interface the transfer targets), observations normalised, an initial action
# noise of exp(-1), a learning rate decaying linearly to 0 and a contact bonus of 2 on top of
# the paper's eq. 6 reward. TennisValidation keeps the weights that intercept the most of 200
# validation launches (every 50k steps) and stops at the first validation reaching 0.98;
# n_timesteps is the cap. benchmarks/RESULTS.md has what it reaches.
Tennis2D-v0:
  n_timesteps: 800000
  policy: MlpPolicy
  n_envs: 8
  normalize: {norm_obs: true, norm_reward: false}
  env_kwargs:
    n_joints: 4
    control: pose
    contact_bonus: 2.0
  n_steps: 256
  batch_size: 256
  learning_rate: lin_3e-4
  gamma: 0.99
  policy_kwargs:
    net_arch: [128, 128]
    log_std_init: -1.0
  callback: coachgan_sb3.coachgan.tennis.expert.TennisValidation

# ModelBasedDDPG (coachgan_sb3.mbddpg) in rl-baselines3-zoo's format on the benchmark envs of
# benchmarks/mbddpg_vs_ddpg.py:
#   python -m coachgan_sb3.zoo train --algo mbddpg --env Pendulum-v1
# An entry holds only what every algorithm of the benchmark shares (learning rate, buffer,
# warm-up, batch, tau, gamma, actor/critic sizes, action noise) and the budget: ModelBasedDDPG's
# own settings are its constructor's defaults on every env (benchmarks/mbddpg_setup.py refuses
# others). The shared ones are rl-baselines3-zoo's DDPG Pendulum settings with a shorter warm-up.
Pendulum-v1:
  n_timesteps: 20000
  policy: MlpPolicy
  learning_rate: !!float 1e-3
  buffer_size: 200000
  learning_starts: 300
  batch_size: 256
  tau: 0.005
  gamma: 0.98
  train_freq: 1
  noise_type: normal
  noise_std: 0.1
  policy_kwargs:
    net_arch: [400, 300]

Reacher-v5: &reacher
  n_timesteps: 50000
  policy: MlpPolicy
  learning_rate: !!float 1e-3
  buffer_size: 200000
  learning_starts: 300
  batch_size: 256
  tau: 0.005
  gamma: 0.98
  train_freq: 1
  noise_type: normal
  noise_std: 0.1
  policy_kwargs:
    net_arch: [400, 300]

# This package's reacher with three links: Reacher-v5's reward, one more joint
PlanarReacher-v0:
  <<: *reacher
  env_kwargs:
    n_links: 3

# A balance task that ends by true terminations (the pole past 0.2 rad), SB3's discount
InvertedPendulum-v5:
  n_timesteps: 20000
  policy: MlpPolicy
  learning_rate: !!float 1e-3
  buffer_size: 200000
  learning_starts: 300
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  noise_type: normal
  noise_std: 0.1
  policy_kwargs:
    net_arch: [400, 300]

# A second one (a double pendulum on a cart, its tip below 1 m)
InvertedDoublePendulum-v5:
  n_timesteps: 40000
  policy: MlpPolicy
  learning_rate: !!float 1e-3
  buffer_size: 200000
  learning_starts: 300
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  noise_type: normal
  noise_std: 0.1
  policy_kwargs:
    net_arch: [400, 300]

# ModelBasedDDPG (coachgan_sb3.mbddpg) in rl-baselines3-zoo's format, the settings of the
# benchmark envs of benchmarks/mbddpg_vs_ddpg.py:
#   python -m coachgan_sb3.zoo train --algo mbddpg --env Pendulum-v1
# learning rate, buffer, warm-up, batch, tau, gamma, actor/critic sizes and action noise are
# the settings every algorithm of the benchmark gets (rl-baselines3-zoo's DDPG Pendulum
# settings with a shorter warm-up); the rest are ModelBasedDDPG's own.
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
  # two actor-critic updates per env step, G/r/D_m every other step, 300 model warm-up updates
  gradient_steps: 2
  model_train_freq: 4
  model_warmup_steps: 300
  adversarial_weight: 0.1
  transition_critic_steps: 1
  policy_kwargs:
    net_arch: [400, 300]
    model_net_arch: [128, 128]

# On the reachers: one update per env step, the models at each, and the critic's policy
# correction (without it V does not follow the actor's returns; see benchmarks/RESULTS.md)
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
  gradient_steps: 1
  model_train_freq: 1
  model_warmup_steps: 300
  adversarial_weight: 0.1
  transition_critic_steps: 1
  policy_correction: true
  policy_kwargs:
    net_arch: [400, 300]
    model_net_arch: [128, 128]

# This package's reacher with three links: Reacher-v5's reward, one more joint
PlanarReacher-v0:
  <<: *reacher
  env_kwargs:
    n_links: 3

# A balance task that ends by true terminations: the termination model's env (the settings of
# Pendulum-v1 but its discount, SB3's default)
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
  gradient_steps: 2
  model_train_freq: 4
  model_warmup_steps: 300
  adversarial_weight: 0.1
  transition_critic_steps: 1
  policy_kwargs:
    net_arch: [400, 300]
    model_net_arch: [128, 128]

# A second balance task that ends by true terminations (a double pendulum on a cart, the tip
# below 1 m): the settings of InvertedPendulum-v5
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
  gradient_steps: 2
  model_train_freq: 4
  model_warmup_steps: 300
  adversarial_weight: 0.1
  transition_critic_steps: 1
  policy_kwargs:
    net_arch: [400, 300]
    model_net_arch: [128, 128]

"""CoachGAN on Tennis2D: the PPO expert recipe, its ISV data (contacts and held-bat replays),
the rebound ISV map and the interception scores."""

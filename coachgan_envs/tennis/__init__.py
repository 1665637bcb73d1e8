"""Tennis2D: the CoachGAN paper's task on a pymunk court."""

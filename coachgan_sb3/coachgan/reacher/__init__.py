"""CoachGAN on the planar reachers: scoring students by the goals their fingertip reaches."""

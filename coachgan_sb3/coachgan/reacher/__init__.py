"""CoachGAN on the planar reachers: the SAC + HER expert recipe and the scores of students by
the goals their fingertip reaches."""

import torch

# The networks here are small: one thread is fastest, and several would fight over CI's two cores.
torch.set_num_threads(1)

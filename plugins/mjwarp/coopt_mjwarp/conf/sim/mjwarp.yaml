name: mjwarp
# Warp device: cpu | cuda | cuda:N | auto; null: the run's device (CUDA: one graph launch per group and control step)
device: null
width: 320
height: 240
# one shard in this process holds the whole batch (kept for the sim group's common keys)
workers: null
executor: inline
# batches return torch tensors on the device (PPO on the same device keeps its rollout there); false: numpy;
# null: tensors on a CUDA device, numpy on the CPU
tensors: null

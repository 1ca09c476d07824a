name: mjwarp
# Warp device: cpu | cuda | cuda:N (CUDA: one graph launch per topology group and control step)
device: cpu
width: 320
height: 240
# one shard in this process holds the whole batch (kept for the sim group's common keys)
workers: null
executor: inline

name: mujoco
# worker processes of a batch; null = the cores free when the batch starts
workers: null
# rollout (mujoco.rollout thread pool) | process | inline
executor: rollout
width: 320
height: 240

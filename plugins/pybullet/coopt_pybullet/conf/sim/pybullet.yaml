name: pybullet
# worker processes of a batch; null = the cores free when the batch starts
workers: null
# process | inline
executor: process
width: 320
height: 240

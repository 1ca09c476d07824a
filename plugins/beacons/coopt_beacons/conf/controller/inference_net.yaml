name: inference_net
# The paper: 6 blocks x 2 layers x 1024 units, max-pool over 4 after each block.
blocks: '${by_budget:{smoke: 2, default: 3, paper: 6}}'
layers_per_block: 2
width: '${by_budget:{smoke: 64, default: 256, paper: 1024}}'
pool: 4
batchnorm: true
input_transform: none

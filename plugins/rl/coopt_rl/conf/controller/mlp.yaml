# Design-conditioned Gaussian MLP actor-critic (observations normalized inside the policy, design
# features appended): the default policy of trainer 'ppo'. 3 x 128 tanh as in the thesis.
name: mlp
hidden: [128, 128, 128]
log_std_init: 0.0

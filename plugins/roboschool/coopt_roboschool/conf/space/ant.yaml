name: ant
low_scale: 0.5
high_scale: 1.5

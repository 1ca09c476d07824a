# A real result in minutes on a laptop.
name: default

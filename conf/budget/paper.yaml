# The thesis's own schedule (days on a cluster).
name: paper

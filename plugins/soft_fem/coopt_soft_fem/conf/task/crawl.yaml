name: crawl
episode_seconds: "${by_budget:{smoke: 3.0, default: 20.0, paper: 20.0}}"
forward_angle: 22.5

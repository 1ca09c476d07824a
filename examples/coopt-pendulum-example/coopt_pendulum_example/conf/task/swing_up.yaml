name: swing_up
horizon: 100

name: articulated_grammar
grammar: hexapod
max_nodes: null
default: null
density: 1000.0
friction: 1.5
min_height: 0.08

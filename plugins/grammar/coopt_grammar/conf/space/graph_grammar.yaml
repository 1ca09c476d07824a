name: graph_grammar
grammar: hexapod
max_nodes: null
default: null

# What `coopt run` runs when the command line names no design space: beacon placement and inference
# on a built-in office floor plan (thesis chapter 2), one to two minutes on a laptop.
space: beacon_grid
# Further overrides of the default experiment (the command line's own come after them).
overrides: []
plugin_hint: "The default experiment comes with the 'beacons' plugin: pip install -e plugins/beacons."

# Any experiment in under a minute on 2 cores; the tests use it.
name: smoke

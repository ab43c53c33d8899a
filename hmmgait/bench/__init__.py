"""Benchmarks behind ``hmmgait bench``: each module's run(quick) returns a flat dict of figures."""

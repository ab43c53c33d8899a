"""Compatibility shim: the numpy kernels live in :mod:`hmmgait.graph.kernels`."""
from hmmgait.graph.kernels import *  # noqa: F401,F403
from hmmgait.graph.kernels import __all__  # noqa: F401

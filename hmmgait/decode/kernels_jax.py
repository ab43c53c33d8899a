"""Compatibility shim: the JAX kernels live in :mod:`hmmgait.graph.kernels_jax`."""
from hmmgait.graph.kernels_jax import *  # noqa: F401,F403
from hmmgait.graph.kernels_jax import __all__  # noqa: F401

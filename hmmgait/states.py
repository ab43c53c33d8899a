"""Compatibility shim: the state space lives in :mod:`hmmgait.graph.states`."""
from hmmgait.graph.states import (ADVANCE, DEFAULT_STATE_SPACE, STAY, SUCCESSOR_KINDS,  # noqa: F401
                                  TURN_MINUS, TURN_PLUS, StateSpace)

"""The graph model under every decoder: states, transitions, heading ↔ view, kernels.

* :mod:`~hmmgait.graph.states` — :class:`StateSpace` (poses × views, the
  64×4 successor table, ⊞/⊟, TE distances);
* :mod:`~hmmgait.graph.transitions` — :class:`Transitions`, the one tied
  stay/advance/turn prior (from fps and cadence, leak, M-step);
* :mod:`~hmmgait.graph.heading` — heading ↔ view bins;
* :mod:`~hmmgait.graph.kernels` / :mod:`~hmmgait.graph.kernels_jax` —
  sparse log-space forward/backward/Viterbi returning named posteriors.

Nothing here imports classify/ or decode/: both build on this layer.
"""
from hmmgait.graph.heading import heading_to_view, view_heading_deg, wrap_deg
from hmmgait.graph.states import (ADVANCE, DEFAULT_STATE_SPACE, STAY, SUCCESSOR_KINDS,
                                  TURN_MINUS, TURN_PLUS, StateSpace)
from hmmgait.graph.transitions import (DEFAULT_CADENCE_HZ, DEFAULT_FPS, Transitions,
                                       stay_probability)

__all__ = ["StateSpace", "DEFAULT_STATE_SPACE", "STAY", "ADVANCE", "TURN_MINUS", "TURN_PLUS",
           "SUCCESSOR_KINDS", "Transitions", "stay_probability", "DEFAULT_FPS",
           "DEFAULT_CADENCE_HZ", "heading_to_view", "view_heading_deg", "wrap_deg"]

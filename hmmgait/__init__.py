"""hmmgait: gait pose, viewpoint and path from monocular (aerial) video.

The published UAV gait system (perspective correction, silhouette HOG,
ECOC SVM bank, hard-gated dynamic classifier selection) and, on the same
64-state transition graph and the same calibrated scores, probabilistic
sequence decoders (masked HMM, conditional model over the C4 bank,
particle filters).  See DESIGN.md for the conventions.
"""
from hmmgait.graph.states import StateSpace, DEFAULT_STATE_SPACE

__version__ = "0.1.0"
__all__ = ["StateSpace", "DEFAULT_STATE_SPACE", "__version__"]

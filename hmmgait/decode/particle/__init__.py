"""Particle filters on the paper's graph (DESIGN.md, "Particle filters").

* ``pf`` (:class:`ParticleFilter`, :mod:`.discrete`) — a discrete particle
  filter over the 64 states with the graph's transitions; it converges to
  the exact forward filter as the particle count grows; ``smooth=True`` adds
  a forward-filtering backward-sampling smoother.
* ``pf-heading`` (:class:`HeadingFilter`, :mod:`.heading`) — a continuous
  filter over (gait phase, heading, cadence) whose heading is not quantised.

What both share (resampling on a seeded Generator, ESS, weighted
log-normalisation, input checks) is in the private :mod:`._common`.
"""
from hmmgait.decode.particle._common import RESAMPLERS, resample_indices
from hmmgait.decode.particle.discrete import (ParticleFilter, ParticleFilterResult,
                                              backward_sample, particle_filter)
from hmmgait.decode.particle.heading import (HeadingFilter, HeadingFilterResult,
                                             c4_vote_log_evidence, heading_filter)

__all__ = ["ParticleFilter", "HeadingFilter", "particle_filter", "backward_sample",
           "heading_filter", "c4_vote_log_evidence", "ParticleFilterResult",
           "HeadingFilterResult", "RESAMPLERS", "resample_indices"]

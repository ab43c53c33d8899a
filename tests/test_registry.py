"""The decoder registry is one explicit table, and what a decoder declares it
needs (``needs``) is what it really asks for."""
from __future__ import annotations

import numpy as np
import pytest

from hmmgait.decode import registry
from hmmgait.decode.scores import ArrayScores
from hmmgait.errors import HmmgaitError


def _scores(rng, T=30, c4=True, c64=True):
    S = 64
    c64_loss = rng.normal(size=(T, S))            # drawn first: the same C64 with or without C4s
    c4_loss = rng.normal(size=(T, S, 4))
    return ArrayScores(c4_loss=c4_loss if c4 else None, c64_loss=c64_loss if c64 else None)


def test_one_table_names_every_decoder_of_design_md():
    design = ["c64", "dcs", "hmm-viterbi", "hmm-smooth", "hmm-filter", "hmm-lag",
              "cond-viterbi", "cond-smooth", "beam", "pf", "pf-heading"]
    assert registry.DECODER_NAMES == tuple(registry.DECODERS)
    assert registry.available()[:len(design)] == design
    for name in registry.available():
        cls, fixed = registry.DECODERS[name]
        assert registry.get(name) is cls
        assert registry.config(name).name == name      # the fixed fields make the name


def test_importing_a_decoder_module_registers_nothing():
    import hmmgait.decode.hmm as hmm
    assert not hasattr(hmm, "register")


@pytest.mark.parametrize("name", registry.DECODER_NAMES)
def test_needs_is_declared_and_truthful(name):
    needs = registry.needs(name)
    assert needs and needs <= {"c64", "c4"}
    rng = np.random.default_rng(0)
    kw = {"n_particles": 64} if name.startswith("pf") else {}
    if "c4" not in needs:
        # a decoder that says it needs no C4 decodes C64-only scores, identically
        lean = registry.decode(name, _scores(np.random.default_rng(1), c4=False), init_state=3, **kw)
        full = registry.decode(name, _scores(np.random.default_rng(1)), init_state=3, **kw)
        np.testing.assert_array_equal(lean.states, full.states)
    if "c64" in needs and "c4" not in needs:
        with pytest.raises(HmmgaitError):          # and says so when the C64 is absent
            registry.decode(name, _scores(rng, c64=False), init_state=3, **kw)


def test_unknown_name_lists_the_table():
    with pytest.raises(ValueError, match="available: c64, dcs"):
        registry.get("nope")


def test_every_decoder_has_exactly_one_description():
    from hmmgait.decode import registry

    assert set(registry.DESCRIPTIONS) == set(registry.DECODERS)
    assert all(registry.describe(n) and "\n" not in registry.describe(n)
               for n in registry.available())

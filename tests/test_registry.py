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


@pytest.mark.parametrize("name,options", [("beam", {"width": 4, "combine": "hybrid"}),
                                          ("hmm-lag", {"lag": 10, "p_stay": 0.6}),
                                          ("pf", {"seed": 5, "n_particles": 50}),
                                          ("dcs", {})])
def test_spec_rebuilds_the_configuration_and_names_only_what_differs(name, options):
    """A configuration crosses a JSON boundary (a sweep task) as its name and the
    options set away from the defaults, and is rebuilt equal."""
    import json

    cfg = registry.config(name, **options)
    got_name, got = registry.spec(cfg)
    assert got_name == name and got == options
    assert registry.config(got_name, **json.loads(json.dumps(got))) == cfg
    # a default given explicitly is not an option
    assert registry.spec(registry.config(name, **{k: getattr(registry.config(name), k)
                                                  for k in options}))[1] == {}


def test_spec_refuses_what_json_cannot_carry():
    from hmmgait.errors import HmmgaitError
    from hmmgait.graph.transitions import Transitions

    with pytest.raises(HmmgaitError, match="JSON"):
        registry.spec(registry.config("hmm-viterbi", transitions=Transitions(p_stay=0.6)))


def test_decode_and_run_decoder_apply_one_seed_and_rate_rule():
    """registry.decode and run_decoder build the same configuration from a name,
    seed and frame rate (registry.run_config); a ready configuration keeps its
    own seed and takes the rate only where it sets none."""
    from hmmgait.run.decoder import decoder_config

    a = registry.run_config("pf-heading", {}, seed=3, fps=60.0)
    assert a == decoder_config("pf-heading", seed=3, fps=60.0)
    assert (a.seed, a.fps) == (3, 60.0)
    assert registry.run_config("pf-heading", {"seed": 7}, seed=3).seed == 7   # an option wins
    ready = registry.config("pf-heading", seed=7)
    assert registry.run_config(ready, seed=3, fps=25.0) == registry.config("pf-heading", seed=7,
                                                                          fps=25.0)
    assert registry.needs(ready) == registry.needs("pf-heading")


def test_needs_follow_the_configuration_s_fields():
    # declared by the configuration, so the same name can need more or less
    assert registry.needs("cadence-smooth") == {"c64"}
    assert registry.needs("cadence-smooth", {"c4_weight": 3.0}) == {"c64", "c4"}
    assert registry.needs(registry.config("cadence-lag", c4_weight=1.0)) == {"c64", "c4"}
    for name in ("pf", "pf-heading", "pf-heading-lag"):
        assert registry.needs(name) == {"c64", "c4"}                  # auto: either
        assert registry.needs(name, {"evidence": "c64"}) == {"c64"}
        assert registry.needs(name, {"evidence": "c4"}) == {"c4"}
    from hmmgait.run.streaming import needs_c4
    assert not needs_c4("cadence-smooth") and needs_c4("cadence-smooth", {"c4_weight": 2.0})
    with pytest.raises(ValueError, match="not both"):
        registry.needs(registry.config("dcs"), {"q": 3})
    # and what they declare is true: C4-only scores suffice for evidence="c4"
    rng = np.random.default_rng(4)
    for name in ("pf", "pf-heading"):
        lean = registry.decode(name, _scores(np.random.default_rng(5), c64=False), init_state=3,
                               n_particles=64, evidence="c4")
        full = registry.decode(name, _scores(np.random.default_rng(5)), init_state=3,
                               n_particles=64, evidence="c4")
        np.testing.assert_array_equal(lean.states, full.states)
    with pytest.raises(HmmgaitError):
        registry.decode("pf-heading", _scores(rng, c64=False), init_state=3, n_particles=64,
                        evidence="c64")


def test_the_commands_build_configurations_in_one_place():
    """decode, evaluate and a collection build their decoders with
    _checks.decoder_configs; bad input fails there naming the flag."""
    from hmmgait.commands._checks import decoder_configs
    from hmmgait.errors import HmmgaitError

    got = decoder_configs(["beam", "pf"], {"beam": {"width": 3}}, seed=4)
    assert got == [registry.config("beam", width=3), registry.config("pf", seed=4)]
    with pytest.raises(HmmgaitError, match="--decoders: unknown decoder"):
        decoder_configs(["nope"])
    with pytest.raises(HmmgaitError, match="--decoder-option pf.seed: decoder 'pf' is not"):
        decoder_configs(["beam"], {"pf": {"seed": 1}})
    with pytest.raises(HmmgaitError, match="--decoder-option for beam: .*unknown option"):
        decoder_configs(["beam"], {"beam": {"wdth": 3}})

"""The comparison figures: styles, error classes (known answers) and the files."""
import numpy as np

from hmmgait.decode import registry
from hmmgait.decode.result import Decoding
from hmmgait.evaluation.plots import (decoder_style, error_codes, plot_comparison,
                                      plot_confusions)
from hmmgait.graph.states import DEFAULT_STATE_SPACE as SP
from hmmgait.path.trajectory import integrate_states


def test_every_decoder_has_its_own_colour_and_line_style():
    names = registry.available() + ["cadence-a", "cadence-b", "cadence-c"]
    styles = [decoder_style(n, names) for n in names]
    colours = [s["color"] for s in styles]
    dashes = [str(s["linestyle"]) for s in styles]
    assert len(set(colours)) == len(names) and len(set(dashes)) == len(names)
    assert decoder_style("dcs") == decoder_style("dcs", ["pf", "dcs"])   # stable across figures


def test_error_codes_by_hand():
    s = lambda p, v: int(SP.index(p, v))
    true = np.array([s(1, 5), s(1, 5), s(1, 5), s(1, 5), s(1, 5), s(1, 5), s(1, 5)])
    est = np.array([s(1, 5), s(2, 4), s(8, 5), s(3, 5), s(1, 7), s(4, 1), s(1, 5)])
    miss = np.array([0, 0, 0, 0, 0, 0, 1], bool)
    # right, one pose + one view off (TE), P8 is one from P1 (cyclic), two poses off,
    # two views off, both off, missing
    np.testing.assert_array_equal(error_codes(true, est, miss), [0, 1, 1, 2, 3, 4, 5])


def test_figures_are_written(tmp_path):
    rng = np.random.default_rng(0)
    true = SP.index(np.arange(300) // 4 % 8 + 1, np.full(300, 5))
    decs, trajs = {}, {}
    for n in ("c64", "dcs", "cadence-x"):
        st = true.copy()
        flip = rng.random(300) < 0.1
        st[flip] = SP.index(rng.integers(1, 9, flip.sum()), 5)
        decs[n] = Decoding(decoder=n, states=st, missing=rng.random(300) < 0.02)
        trajs[n] = integrate_states(st)
    xy = integrate_states(true).xy
    p = plot_comparison(tmp_path / "c.png", true, xy, decs, trajs, title="t", window=100)
    assert p.stat().st_size > 20_000
    conf = np.diag(np.full(8, 10)) + 1
    assert plot_confusions(tmp_path / "m.png", conf, conf).stat().st_size > 20_000

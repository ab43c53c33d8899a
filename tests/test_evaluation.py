"""Evaluation helpers: recovery time, perspective target, option parsing, cache key."""
import numpy as np
import pytest

from hmmgait.commands.evaluate import parse_decoder_options, parse_list
from hmmgait.evaluation.scenarios import (TRAIN_ELEVATION_DEG, format_table, recovery_frames,
                                scenario_homography)
from hmmgait.graph.states import StateSpace

SS = StateSpace()


def test_recovery_frames_counts_until_a_correct_run():
    true = SS.index((np.arange(40) // 3) % 8 + 1, np.full(40, 5))
    pred = true.copy()
    pred[:7] = SS.index(1, 1)                       # view 4 away: wrong
    pred[9] = SS.index(SS.pose(int(true[9])), 1)    # one more wrong frame inside the run
    assert recovery_frames(true, pred, run=5) == 10
    assert recovery_frames(true, true, run=5) == 0
    # a transitional error (one pose off) does not count as wrong
    off_by_one = SS.index(SS.pose_plus(SS.pose(true)), SS.view(true))
    assert recovery_frames(true, off_by_one, run=5) == 0
    assert recovery_frames(true, np.full(40, SS.index(1, 1)), run=5) is None


def test_perspective_target_is_the_training_elevation():
    K = np.array([[1500.0, 0, 640], [0, 1500.0, 360], [0, 0, 1]])
    H = scenario_homography({"elevation_deg": TRAIN_ELEVATION_DEG, "K": K})
    np.testing.assert_allclose(H, np.eye(3), atol=1e-12)
    assert TRAIN_ELEVATION_DEG == pytest.approx(18.435, abs=1e-3)   # arctan(10/30)
    H40 = scenario_homography({"elevation_deg": 53.13, "K": K})
    assert not np.allclose(H40, np.eye(3))
    with pytest.raises(ValueError, match="elevation_deg"):
        scenario_homography({"K": K})


def test_decoder_option_parsing():
    opts = parse_decoder_options(["beam.width=4", "hmm-lag.lag=10", "cond-viterbi.combine=hybrid"])
    assert opts == {"beam": {"width": 4}, "hmm-lag": {"lag": 10},
                    "cond-viterbi": {"combine": "hybrid"}}
    with pytest.raises(ValueError, match="DECODER.NAME=VALUE"):
        parse_decoder_options(["width=4"])
    assert parse_list("10, 20", "--height", float) == [10.0, 20.0]
    with pytest.raises(ValueError, match="--height"):
        parse_list("10,x", "--height", float)


def test_format_table_shows_missing_values_as_dashes():
    text = format_table([{"scenario": "s2", "decoder": "dcs", "e_pose_te": 12.5,
                          "recovery_frames": None}], columns=("scenario", "decoder", "e_pose_te",
                                                              "recovery_frames"))
    lines = text.splitlines()
    assert lines[0].split() == ["scenario", "decoder", "e_pose_te", "recover"]
    assert lines[2].split() == ["s2", "dcs", "12.5", "-"]


def test_cache_key_changes_with_the_code(tmp_path, monkeypatch):
    from hmmgait.run import workflow
    a = workflow.code_fingerprint()
    assert a == workflow.code_fingerprint() and len(a) == 10
    fake = tmp_path / "hmmgait"
    for name in workflow._BANK_SOURCES:
        p = fake / name
        if name.endswith(".py"):
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text("x = 1\n")
        else:
            p.mkdir(parents=True, exist_ok=True)
            (p / "m.py").write_text("y = 2\n")
    monkeypatch.setattr(workflow, "__file__", str(fake / "run" / "workflow.py"))
    b = workflow.code_fingerprint()
    (fake / "vision" / "m.py").write_text("y = 3\n")
    assert workflow.code_fingerprint() != b

"""``hmmgait train`` end to end: synth folder → features → bank → model folder."""
import json

import pytest

from hmmgait.cli import main


def test_train_refuses_a_missing_data_folder(tmp_path, capsys):
    rc = main(["train", "--data", str(tmp_path / "nope"), "--out", str(tmp_path / "m")])
    assert rc == 2
    assert "nope" in capsys.readouterr().err


def test_train_refuses_a_bad_calibration_fraction(tmp_path, capsys):
    rc = main(["train", "--data", str(tmp_path), "--out", str(tmp_path / "m"),
               "--calibration-fraction", "1.5"])
    assert rc == 2
    assert "--calibration-fraction" in capsys.readouterr().err


@pytest.mark.slow
def test_train_command_writes_a_loadable_bank(tmp_path, capsys):
    from hmmgait.classify.store import load_bank
    from hmmgait.synth.io import read_synth
    from hmmgait.synth.scenarios import generate

    data = tmp_path / "train"
    generate("train", seed=0, frames=192, rgb=False, out=data, progress=False)   # 3 a state
    out = tmp_path / "model"
    rc = main(["train", "--data", str(data), "--features", "hog", "--out", str(out),
               "--seed", "1", "--quiet"])
    assert rc == 0
    assert "trained" in capsys.readouterr().out
    report = json.loads((out / "training_report.json").read_text())
    assert report["n_samples"] + report["data"][0]["missing"] == 192
    assert report["c64_learners"] == 2016 and report["c4_learners"] == 384
    assert report["c64"]["after"]["log_loss"] <= report["c64"]["before"]["log_loss"]
    bank = load_bank(out, expect_features={"name": "hog"})
    assert bank.n_features == 32292 and bank.has_c64
    # HOG is sparse: the dual form is far smaller than C64's dense float32 weights
    assert json.loads((out / "bank.json").read_text())["storage"] == "dual"
    assert report["model_bytes"] < 2016 * 32292 * 4 / 5
    # the saved bank recognises most of its own training silhouettes
    from hmmgait.run.pipeline import features_from_masks
    s = read_synth(data)
    fs = features_from_masks(s.masks[:64])
    keep = ~fs.missing
    acc = (bank.c64_loss(fs.features[keep]).argmin(1) == s.labels["state"][:64][keep]).mean()
    assert acc > 0.9

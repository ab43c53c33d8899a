"""Output that says whether a figure is fine: synth's graph violations and size
line, train's held-out accuracy and calibration."""
from hmmgait.commands.synth import format_height, size_line, violation_verdict
from hmmgait.commands.train import verdicts


def test_graph_violation_verdicts():
    assert "fine" in violation_verdict({"graph_violation_rate": 0.0102})
    assert "1.02 %" in violation_verdict({"graph_violation_rate": 0.0102})
    assert "acceptable" in violation_verdict({"graph_violation_rate": 0.03})
    assert "HIGH" in violation_verdict({"graph_violation_rate": 0.08})
    assert "fine" in violation_verdict({})


def test_size_line_counts_every_file(tmp_path):
    (tmp_path / "frames.avi").write_bytes(b"x" * 1_500_000)
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "a.csv").write_bytes(b"x" * 2_000)
    line = size_line(tmp_path)
    assert line.startswith("disk: 1.5 MB in ") and "frames.avi 1.5 MB" in line and "2 KB" in line


def test_heights_print_alike():
    assert format_height(10.0) == format_height(10) == "10 m"
    assert format_height(1.2) == "1.2 m" and format_height(None) == "-"


def _rep(c64_acc, ece, c4_acc=0.8):
    return {"c64": {"after": {"accuracy": c64_acc, "ece": ece}},
            "c4": {"after": {"ece": ece}}, "c4_heldout_accuracy_mean": c4_acc}


def test_train_verdicts_against_chance():
    good = verdicts(_rep(0.516, 0.03))
    assert "51.6 % vs chance 1.6 %" in good[0] and "fine" in good[0] and "good" in good[0]
    assert "vs chance 25 %" in good[1] and "fine" in good[1]
    bad = verdicts(_rep(0.05, 0.2, c4_acc=0.3))
    assert "ALARMING" in bad[0] and "POOR" in bad[0] and "ALARMING" in bad[1]
    assert "low" in verdicts(_rep(0.2, 0.07))[0] and "fair" in verdicts(_rep(0.2, 0.07))[0]

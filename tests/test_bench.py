"""``hmmgait bench --quick``: every required figure is present, named with
its unit, and plausible (ratios positive, DCS's 6 learners against C64's 2016)."""
import json
import math

import pytest

from hmmgait.cli import main

REQUIRED = ["hog.silhouettes_per_s", "front_end.ratio_to_jpeg_decode", "decode.frames_per_s",
            "cadence.smooth_frames_per_s", "cadence.ratio_to_hmm_smooth",
            "dcs_vs_c64.binary_evals_per_frame.dcs", "dcs_vs_c64.binary_evals_per_frame.c64",
            "viterbi.speedup_vs_hmmlearn", "forward_backward.speedup_vs_hmmlearn",
            "viterbi.speedup_vs_dynamax", "forward_backward.speedup_vs_dynamax",
            "batch.frames_per_s", "pf_heading.particles_1000.frames_per_s", "bank.train_s",
            "long_video.frames_100000.peak_mb", "demo_quick.peak_mb", "people.ratio_to_jpeg_decode"]


def test_bench_package_docstring_is_the_one_line():
    from pathlib import Path

    import hmmgait.bench as b
    text = Path(b.__file__).read_text()
    assert text == ('"""Benchmarks behind ``hmmgait bench``: each module\'s run(quick) returns '
                    'a flat dict of figures."""\n')


@pytest.mark.slow
def test_bench_quick_writes_every_required_figure(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--json", str(out)]) == 0
    fig = json.loads(out.read_text())
    assert fig["bench.failed"] == []
    missing = [k for k in REQUIRED if k not in fig]
    assert not missing, missing
    for k in REQUIRED:
        v = fig[k]
        if v is None:                      # skipped figures say why
            assert fig.get("memory.reason") or fig.get("dynamax.reason")
            continue
        assert isinstance(v, (int, float)) and math.isfinite(v) and v > 0, (k, v)
    assert fig["dcs_vs_c64.binary_evals_per_frame.dcs"] == 6.0
    assert fig["dcs_vs_c64.binary_evals_per_frame.c64"] == 2016.0
    assert fig["viterbi.same_path_as_hmmlearn"] is True
    assert fig["decode.same_scores_1_and_2_workers"] is True
    assert fig["decode.parallel_1000_frames.same_scores"] is True
    assert fig["decode.speedup_2_workers_1000_frames"] > 0
    assert fig["batch.same_as_single_kernel"] is True
    # flat: every value is a number, a string, a bool, null or a list of names
    assert all(not isinstance(v, dict) for v in fig.values())

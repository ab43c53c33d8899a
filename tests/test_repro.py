"""`hmmgait repro` and paper_repro/: the embedded tables, cells, table assembly,
the findings checks, argument errors and one --quick run end to end."""
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from hmmgait.cli import main
from hmmgait.decode import registry
from paper_repro import cells as C
from paper_repro.findings import evaluate_findings, paper_as_rows
from paper_repro.run import best_soft, gains

T1, T2, T3 = C.TABLES


# ----------------------------------------------------------- the embedded tables
def test_embedded_tables_equal_the_shared_ones():
    from hmmgait.util.reference import reference_dir
    ref = reference_dir()
    f = None if ref is None else ref / "paper" / "tables.json"
    if f is None or not f.is_file():
        pytest.skip("the reference tables (../shared/reference/paper/tables.json or "
                    "$HMMGAIT_REFERENCE/paper/tables.json) are absent: nothing to compare "
                    "paper_repro/paper_tables.json with")
    shared = json.loads(f.read_text())
    for k in shared:
        if k != "source":
            assert C.PAPER[k] == shared[k], k


# ----------------------------------------------------------- cells
def test_cells_follow_the_paper_and_share_s2_at_10m():
    t1 = {p["experiment"]: cols["hog"] for p, cols in C.table_cells(T1)}
    assert t1["mobo"] == C.Cell("mobo", 1.2, 35)              # the scenario's default height
    assert t1["humaneva"] == C.Cell("humaneva", 1.6, 130)
    assert t1["s1"] == C.Cell("s1", 2.0, 250)
    assert t1["s2"] == C.Cell("s2", 10.0, 787)                # Table 1's 784 → 787
    assert t1["s3"] == C.Cell("s3", 10.0, 1652)
    t2 = C.table_cells(T2)
    assert [c["cnn"] for _, c in t2][2] == C.Cell("s2", 10.0, 787, "off", "cnn")
    assert all(c["hog"] in t1.values() for _, c in t2)       # Table 2's HOG = Table 1's cells
    t3 = [(p["height_m"], p["mode"], c["hog"]) for p, c in C.table_cells(T3)]
    assert t3[0][2] == t1["s2"]                               # "none" at 10 m = Table 1's s2
    assert [(h, c.perspective, c.frames) for h, _, c in t3[1:]] == [
        (20.0, "off", 784), (20.0, "on", 784), (30.0, "off", 810), (30.0, "on", 810),
        (40.0, "off", 817), (40.0, "on", 817)]
    assert all(isinstance(c.height, float) for c in C.all_cells())
    # 5 (Table 1) + 3 CNN (Table 2) + 6 (Table 3 beyond 10 m) distinct cells
    assert len(C.all_cells()) == 14 and len(C.all_cells(cnn=False)) == 11
    quick = C.all_cells(quick=True)
    assert len(quick) == 14 and max(c.frames for c in quick) == C.QUICK_FRAMES
    assert C.Cell("mobo", 1.2, 35) in quick                   # fewer than the quick cap


def test_tasks_run_every_decoder_per_cell_and_seed():
    tasks = C.tasks_for(C.all_cells(cnn=False), [0, 2])
    assert len(tasks) == 22
    assert all(t.fn == "hmmgait.sweep.tasks:evaluate_task" for t in tasks)
    assert all(t.kwargs["decoders"] == registry.available() for t in tasks)
    assert {t.kwargs["seed"] for t in tasks} == {0, 2}


# ----------------------------------------------------------- table assembly
def _records(value_of):
    """Hand-made index: every cell × seed 0, 1 with e_* = value_of(cell, seed, decoder, field)."""
    idx = {}
    for cell in C.all_cells():
        for s in (0, 1):
            idx[cell.key(s)] = {d: {"decoder": d, **{f: value_of(cell, s, d, f) for f in
                                                   ("e_pose_te", "e_pose_no_te", "e_view_te",
                                                    "e_view_no_te", "trajectory_error")}}
                                for d in ("c64", "dcs", "pf")}
    return idx


def test_assembly_means_and_spreads_by_hand():
    # seed 0 → 10, seed 1 → 20 (+ 1 for no-TE, + 100 for CNN, + 1000 for views)
    def val(cell, s, d, f):
        v = 10.0 * (s + 1) + (1.0 if "no_te" in f else 0.0) + (100.0 if cell.features == "cnn" else 0)
        return v + (1000.0 if "view" in f else 0.0) if f != "trajectory_error" else None
    idx = _records(val)
    sd = math.sqrt(50.0)                                      # sd of (10, 20), ddof 1
    rows = C.assemble_rows(T1, idx, [0, 1], ["c64", "dcs", "pf"])
    assert len(rows) == 5 and rows[3]["paper"]["frames"] == 784   # the paper's row unchanged
    o = rows[0]["ours"]["dcs"]
    assert o["e_pose_te"] == pytest.approx({"mean": 15.0, "sd": sd, "n": 2})
    assert o["e_view_no_te"] == pytest.approx({"mean": 1016.0, "sd": sd, "n": 2})
    assert o["trajectory_error"] == {"mean": None, "sd": None, "n": 0}   # mobo: no path length
    t2 = C.assemble_rows(T2, idx, [0, 1], ["dcs"])
    te, no_te = t2[0]["ours"]["dcs"], t2[1]["ours"]["dcs"]
    assert t2[0]["paper"]["te"] and not t2[1]["paper"]["te"]
    assert te["e_pose"]["hog"]["mean"] == 15.0 and no_te["e_pose"]["hog"]["mean"] == 16.0
    assert te["e_view"]["cnn"]["mean"] == 1115.0 and no_te["e_pose"]["cnn"]["mean"] == 116.0
    absent = C.assemble_rows(T2, idx, [0, 1], ["dcs"], absent={"cnn": "no CNN here"})
    assert "cnn" not in absent[0]["ours"]["dcs"]["e_pose"]
    assert absent[0]["absent"] == {"cnn": "no CNN here"}
    # one seed only: sd 0, n 1
    one = C.assemble_rows(T3, idx, [1], ["c64"])
    assert len(one) == 7 and one[2]["ours"]["c64"]["e_pose_te"] == {"mean": 20.0, "sd": 0.0, "n": 1}


def _row(table, pose, view, **paper):
    return {"table": table, "paper": paper,
            "ours": {d: {"e_pose_te": {"mean": pose[d], "sd": 0.0, "n": 1},
                         "e_view_te": {"mean": view[d], "sd": 0.0, "n": 1}} for d in pose}}


def test_best_soft_and_gain_by_hand():
    r = _row(T1, {"c64": 5.0, "dcs": 30.0, "pf": 20.0, "beam": 10.0},
             {"c64": 1.0, "dcs": 12.0, "pf": 2.0, "beam": 15.0}, experiment="s2")
    assert best_soft(r) == "pf"                               # 22 < 25; c64 (6) is not soft
    (g,) = gains([r])
    assert g["best_soft"] == "pf" and g["e_pose_te"]["gain"] == 10.0 and g["e_view_te"]["gain"] == 10.0


# ----------------------------------------------------------- findings
def test_findings_hold_on_the_papers_own_numbers():
    f = evaluate_findings(paper_as_rows())
    assert [x["holds"] for x in f] == [True, True, True, True, None]   # no matrices in tables


def _paper_rows_with(table, match, decoder, field, value, feat=None):
    rows = paper_as_rows()
    for r in rows:
        if r["table"] == table and all(r["paper"].get(k) == v for k, v in match.items()):
            cell = r["ours"][decoder][field]
            (cell[feat] if feat else cell)["mean"] = value
    return rows


def test_each_finding_fails_when_its_claim_is_broken():
    # 1: DCS worse than C64 on s3 pose (paper: 23.5 vs 27.5)
    f = evaluate_findings(_paper_rows_with(T1, {"experiment": "s3"}, "dcs", "e_pose_te", 30.0))
    assert f[0]["holds"] is False and f[1]["holds"] is True
    # 2: DCS view far above C64 on s2 (more than "slightly")
    f = evaluate_findings(_paper_rows_with(T1, {"experiment": "s2"}, "dcs", "e_view_te", 25.0))
    assert f[1]["holds"] is False and f[0]["holds"] is True
    # 3: CNN better than HOG on s3's e_view with TE
    f = evaluate_findings(_paper_rows_with(T2, {"experiment": "s3", "te": True}, "dcs", "e_view",
                                           10.0, feat="cnn"))
    assert f[2]["holds"] is False
    # 3 without the CNN column: not measured rather than yes or no
    rows = paper_as_rows()
    for r in rows:
        if r["table"] == T2:
            for k in ("e_pose", "e_view"):
                r["ours"]["dcs"][k].pop("cnn")
    assert evaluate_findings(rows)[2]["holds"] is None
    # 4: correction that helps at 20 m breaks "at 20 m it hurt"
    f = evaluate_findings(_paper_rows_with(T3, {"height_m": 20, "mode": "pc"}, "dcs", "e_pose_te", 10.0))
    assert f[3]["holds"] is False


def test_view_confusion_finding_by_hand():
    eye = np.diag([50, 50, 50, 50, 50, 50, 50, 50])
    near = eye.copy()
    near[1, 2] = near[3, 2] = 10                              # diagonal views V2, V4 → V3
    f = evaluate_findings(paper_as_rows(), {"s1": {"dcs": near.tolist()}})
    assert f[4]["holds"] is True
    far = near.copy()
    far[0, 4] = 30                                            # V1 → V5: half a circle away
    parts = evaluate_findings(paper_as_rows(), {"s1": {"dcs": far.tolist()}})[4]["parts"]
    assert parts[0]["holds"] is False                         # 30 of 50 errors not a neighbour
    assert parts[1]["holds"] is False                         # V1 now worse than the diagonals


# ----------------------------------------------------------- arguments
@pytest.mark.parametrize("argv,needle", [
    (["--workers", "0"], "--workers must be ≥ 1"),
    (["--dask", "tcp://127.0.0.1:1", "--workers", "2"], "--workers sets the size of a LocalCluster"),
    (["--seeds", "0,x"], "--seeds: 'x' is not an integer"),
    (["--seeds", "1,1"], "seed 1 is given twice"),
    (["--seeds", "-1"], "numbered from 0"),
    (["--seeds", ","], "--seeds must be comma-separated"),
])
def test_bad_arguments_fail_before_any_work(argv, needle, capsys, monkeypatch, tmp_path):
    import paper_repro.run as R
    monkeypatch.setattr(R, "run_repro", lambda *a, **k: pytest.fail("ran despite a bad argument"))
    rc = main(["repro", "--out", str(tmp_path / "o"), *argv])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("hmmgait repro: error: ") and needle in err, err
    assert len(err.strip().splitlines()) == 1


# ----------------------------------------------------------- end to end
@pytest.fixture
def isolated_cache(tmp_path, monkeypatch):
    """A fresh HMMGAIT_CACHE (sweep results, scored scenarios) that reuses the default
    HOG bank (and the CNN bank, if trained) through symlinks, so nothing is retrained."""
    from hmmgait.run.workflow import code_fingerprint, default_bank, default_cache_dir
    default_bank(progress=False, log=lambda *a: None)
    src = default_cache_dir()
    cache = tmp_path / "cache"
    cache.mkdir()
    for kind in ("hog", "cnn"):
        d = src / f"bank-{kind}-seed0-{code_fingerprint()}"
        if (d / "bank.json").is_file():
            os.symlink(d, cache / d.name)
    monkeypatch.setenv("HMMGAIT_CACHE", str(cache))
    return cache


@pytest.mark.slow
def test_quick_repro_writes_every_row_and_decoder(isolated_cache, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["repro", "--quick", "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    doc = json.loads((out / "repro.json").read_text())
    names = registry.available()
    assert doc["decoders"] == names and doc["seeds"] == [0] and doc["quick"]
    rows = doc["rows"]
    for t in C.TABLES:
        mine = [r["paper"] for r in rows if r["table"] == t]
        assert mine == C.PAPER[t]["rows"]       # == the shared tables (checked above)
    for r in rows:
        assert set(r["ours"]) == set(names)
        for d in names:
            if r["table"] == T2:
                feats = {"hog"} | ({"cnn"} if "cnn" not in doc["absent"] else set())
                assert set(r["ours"][d]["e_pose"]) == feats
                assert all(v["n"] == 1 for v in r["ours"][d]["e_view"].values())
            else:
                assert r["ours"][d]["e_pose_te"]["n"] == 1
                assert 0 <= r["ours"][d]["e_view_te"]["mean"] <= 100
    if "cnn" in doc["absent"]:
        assert "--quick" in doc["absent"]["cnn"] and all("cnn" in r["absent"] for r in rows
                                                         if r["table"] == T2)
    # the numbers are those of the cell the row names: re-decode s1 and score it here
    from hmmgait.evaluation.metrics import error_rates
    from paper_repro.decodings import decode_cell
    s1 = next(r for r in rows if r["table"] == T1 and r["paper"]["experiment"] == "s1")
    d = decode_cell(C.Cell(**s1["cells"]["hog"]), 0, ["dcs"])
    dec = d.decodings["dcs"]
    assert len(d.true_states) == C.QUICK_FRAMES
    mine = error_rates(d.true_states, dec.states, missing=dec.missing)["e_pose_te"]
    assert s1["ours"]["dcs"]["e_pose_te"]["mean"] == pytest.approx(mine)
    assert [f["holds"] for f in doc["findings"]] and len(doc["findings"]) == 5
    assert set(doc["view_confusions"]) == {"s1", "s2", "s3"}
    for s, by in doc["view_confusions"].items():
        assert np.asarray(by["dcs"]).sum() == C.QUICK_FRAMES - int(
            np.sum(decode_cell(C.Cell(**next(r for r in rows if r["table"] == T1 and
                                             r["paper"]["experiment"] == s)["cells"]["hog"]),
                               0, ["dcs"]).decodings["dcs"].missing))
    for f in doc["figures"]:
        assert (out / f).stat().st_size > 10_000
    md = (out / "repro.md").read_text()
    assert "Table 3" in md and "QUICK RUN" in md


@pytest.mark.parametrize("module", ["table1", "table2", "table3", "fig_trajectories",
                                    "fig_skeletons", "fig_confusions", "fig_errors", "authors",
                                    "run", "markdown"])
def test_every_script_imports_and_has_a_main(module):
    import importlib
    mod = importlib.import_module(f"paper_repro.{module}")
    assert callable(mod.main) and mod.__doc__


def test_figure_script_without_a_run_says_what_to_do(tmp_path):
    from paper_repro import fig_confusions
    with pytest.raises(SystemExit, match="run `hmmgait repro` first"):
        fig_confusions.main(["--from", str(tmp_path / "none.json")])


def test_authors_rows_say_why_when_the_data_is_absent(tmp_path, monkeypatch):
    from paper_repro.authors import authors_rows
    monkeypatch.setenv("HMMGAIT_REFERENCE", str(tmp_path))       # exists, but holds no data
    a = authors_rows()
    assert a["present"] is False and "lacks c4/ or frames/" in a["reason"]

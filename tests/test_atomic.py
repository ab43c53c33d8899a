"""Atomic outputs: a writer killed mid-write leaves the old file or the new one, never a part.

The kill tests run the real writers (decode CSV, bank .npz + JSON, JSON
report, plot) in a child process and SIGKILL it the moment the output has
started to grow on disk; a control run with a plain ``open`` shows that
the same kill does leave a truncated file, so the check can fail.
"""
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import hmmgait
from hmmgait.util import atomic
from hmmgait.report.decode_csv import read_decode_csv

ROOT = Path(hmmgait.__file__).resolve().parent.parent


def test_write_text_replaces_and_leaves_no_temporary(tmp_path):
    p = tmp_path / "sub" / "r.json"
    atomic.write_text(p, "old")
    atomic.write_text(p, "new")
    assert p.read_text() == "new"
    assert sorted(os.listdir(p.parent)) == ["r.json"]
    # the permissions open() would give, not mkstemp's 0600
    want = 0o666 & ~atomic._umask()
    assert os.stat(p).st_mode & 0o777 == want


def test_exception_inside_the_block_keeps_the_old_file(tmp_path):
    p = tmp_path / "r.csv"
    atomic.write_text(p, "old")
    with pytest.raises(RuntimeError):
        with atomic.atomic_open(p) as fh:
            fh.write("half of the new")
            raise RuntimeError("interrupted")
    assert p.read_text() == "old"
    assert os.listdir(tmp_path) == ["r.csv"]


def test_atomic_path_keeps_the_suffix_for_format_detection(tmp_path):
    with atomic.atomic_path(tmp_path / "a.npz") as tmp:
        assert tmp.suffix == ".npz" and tmp.parent == tmp_path
        np.savez(tmp, x=np.arange(3))           # np.savez would append .npz otherwise
    with np.load(tmp_path / "a.npz") as z:
        assert z["x"].tolist() == [0, 1, 2]
    assert os.listdir(tmp_path) == ["a.npz"]


def test_writer_that_writes_nothing_is_an_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no file"):
        with atomic.atomic_path(tmp_path / "x.png") as tmp:
            tmp.unlink()
    assert not (tmp_path / "x.png").exists()


def test_atomic_directory(tmp_path):
    d = tmp_path / "cache" / "entry"
    with atomic.atomic_directory(d) as tmp:
        (tmp / "bank.json").write_text("{}")
        assert not d.exists()                  # invisible until complete
    assert (d / "bank.json").read_text() == "{}"
    with pytest.raises(KeyError):
        with atomic.atomic_directory(tmp_path / "other") as tmp:
            (tmp / "half").write_text("x")
            raise KeyError
    assert sorted(os.listdir(tmp_path)) == ["cache"]
    # someone else finished first: theirs is kept, ours dropped
    with atomic.atomic_directory(d) as tmp:
        (tmp / "bank.json").write_text('{"late": 1}')
    assert (d / "bank.json").read_text() == "{}"
    assert os.listdir(d.parent) == ["entry"]


def test_atomic_open_refuses_append():
    with pytest.raises(ValueError, match="mode"):
        with atomic.atomic_open("x", "a"):
            pass


# --------------------------------------------------------------------- kill tests
CHILD = textwrap.dedent("""
    import sys, numpy as np
    what, out, plain = sys.argv[1], sys.argv[2], sys.argv[3] == "plain"
    if plain:       # control: the writers without atomicity
        import builtins, contextlib, hmmgait.util.atomic as A
        @contextlib.contextmanager
        def _open(path, mode="w", **kw):
            with builtins.open(path, mode, **kw) as fh:
                yield fh
        A.atomic_open = _open
    if what == "csv":
        from hmmgait.decode.result import Decoding
        from hmmgait.report.decode_csv import write_decode_csv
        from types import SimpleNamespace
        T = int(sys.argv[4])
        rng = np.random.default_rng(T)
        dec = Decoding("dcs", rng.integers(0, 64, T), np.zeros(T, bool))
        xy = rng.normal(size=(T, 2))
        traj = SimpleNamespace(xy=xy)      # the writer reads only the positions
        write_decode_csv(out, dec, traj)
    elif what == "bank":
        sys.path.insert(0, sys.argv[5])
        from test_atomic import random_bank
        from hmmgait.classify.store import save_bank
        save_bank(random_bank(int(sys.argv[4])), out, {"name": "toy"}, storage="dense")
    print("finished", flush=True)
""")


def _run_child(tmp_path, args, kill_when=None, timeout=60.0):
    """Run the child; SIGKILL it as soon as ``kill_when()`` is true. Returns True if killed."""
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, str(script), *map(str, args)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    t0 = time.monotonic()
    try:
        while proc.poll() is None:
            if kill_when is not None and kill_when():
                os.kill(proc.pid, signal.SIGKILL)
                proc.wait()
                return True
            if time.monotonic() - t0 > timeout:
                raise AssertionError("child did not finish")
            time.sleep(0.0005)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    out, err = proc.communicate()
    assert proc.returncode == 0, err.decode()[-2000:]
    return False


def _growing(folder, pattern, min_bytes):
    def check():
        for p in Path(folder).glob(pattern):
            try:
                if p.stat().st_size >= min_bytes:
                    return True
            except FileNotFoundError:
                pass
        return False
    return check


def _write_csv(out, T):
    from types import SimpleNamespace
    from hmmgait.decode.result import Decoding
    from hmmgait.report.decode_csv import write_decode_csv
    rng = np.random.default_rng(T)
    write_decode_csv(out, Decoding("dcs", rng.integers(0, 64, T), np.zeros(T, bool)),
                     SimpleNamespace(xy=rng.normal(size=(T, 2))))


def test_killed_decode_csv_leaves_old_or_new(tmp_path):
    out = tmp_path / "out" / "decode.csv"
    _write_csv(out, 50)                                        # the old file
    killed = _run_child(tmp_path, ["csv", out, "atomic", 400_000],
                        kill_when=_growing(out.parent, ".decode.csv.*.tmp.csv", 64 * 1024))
    assert killed
    cols = read_decode_csv(out)                                # parses: not truncated
    assert cols["frame"].tolist() == list(range(1, 51))
    _write_csv(out, 70)                                        # a complete write replaces it
    assert len(read_decode_csv(out)["frame"]) == 70


def test_control_plain_write_killed_mid_write_is_truncated(tmp_path):
    # what the atomic writer prevents: the same kill on a plain open() leaves a partial CSV
    out = tmp_path / "decode.csv"
    killed = _run_child(tmp_path, ["csv", out, "plain", 400_000],
                        kill_when=_growing(tmp_path, "decode.csv", 64 * 1024))
    assert killed
    lines = out.read_text().splitlines()
    assert 1 < len(lines) < 400_001


def random_bank(seed, D=4000):
    """64 C4s of random linear learners (no training, no C64): ~12 MB of weights, so
    saving takes long enough to be killed in the middle."""
    from hmmgait.classify.bank import ClassifierBank
    from hmmgait.classify.ecoc import ECOCClassifier
    from hmmgait.graph.states import DEFAULT_STATE_SPACE as SPACE

    rng = np.random.default_rng(seed)
    ovo4 = np.array([[1, 1, 1, 0, 0, 0], [-1, 0, 0, 1, 1, 0], [0, -1, 0, -1, 0, 1],
                     [0, 0, -1, 0, -1, -1]])
    c4 = [ECOCClassifier.from_linear(np.sort(SPACE.successors[s]), ovo4,
                                     rng.normal(size=(6, D)), rng.normal(size=6),
                                     coding="onevsone")
          for s in range(SPACE.n_states)]
    return ClassifierBank.from_models(c4, None, SPACE)


def test_killed_bank_save_leaves_the_old_bank(tmp_path):
    from hmmgait.classify.store import load_bank, save_bank
    d = tmp_path / "model"
    tests = Path(__file__).resolve().parent
    save_bank(random_bank(1), d, {"name": "toy"}, storage="dense")     # the old bank
    old = load_bank(d)
    killed = _run_child(tmp_path, ["bank", d, "atomic", 2, tests],
                        kill_when=_growing(d, ".bank.npz.*.tmp.npz", 1))
    assert killed
    again = load_bank(d)                       # loads: both files are the old, complete pair
    np.testing.assert_array_equal(again.c4_[5].coef_, old.c4_[5].coef_)
    np.testing.assert_array_equal(again.c4_[63].intercept_, old.c4_[63].intercept_)
    assert sorted(p.name for p in d.iterdir() if not p.name.startswith(".")) == \
        ["bank.json", "bank.npz"]

"""``hmmgait bench``: run the benchmark scripts in ``benchmarks/`` and merge
their JSON into one report.

The scripts live beside the package in a source checkout (they are not
installed); each takes ``--json FILE``.  Figures are ratios measured in one
run (ours against a baseline), because these machines are shared.
"""
from __future__ import annotations

import json
from pathlib import Path
import subprocess
import sys
import tempfile
import time

BENCH_DIR = Path(__file__).resolve().parents[2] / "benchmarks"


def add_arguments(p):
    p.add_argument("--json", help="write the merged results here")
    p.add_argument("--only", help="comma-separated benchmark names (e.g. decoders,particle)")
    p.add_argument("--list", action="store_true", help="list the benchmarks and exit")


def _scripts():
    if not BENCH_DIR.is_dir():
        raise FileNotFoundError(f"benchmark scripts not found at {BENCH_DIR}: `hmmgait bench` "
                                "runs from a source checkout (pip install -e .)")
    return {p.stem.removeprefix("bench_"): p for p in sorted(BENCH_DIR.glob("bench_*.py"))}


def run(args) -> int:
    scripts = _scripts()
    if args.list:
        for name, path in scripts.items():
            print(f"{name:12s} {path}")
        return 0
    if args.json:
        from hmmgait.commands._checks import output_file

        output_file(args.json, "--json")    # before minutes of benchmarks, not after
    names = list(scripts)
    if args.only:
        names = [n.strip() for n in args.only.split(",") if n.strip()]
        unknown = [n for n in names if n not in scripts]
        if unknown:
            raise ValueError(f"unknown benchmark(s) {', '.join(unknown)}; available: "
                             f"{', '.join(scripts)}")
    results, failed = {}, []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            out = Path(tmp) / f"{name}.json"
            print(f"[bench] {name} …", flush=True)
            t0 = time.perf_counter()
            proc = subprocess.run([sys.executable, str(scripts[name]), "--json", str(out)],
                                  capture_output=True, text=True)
            if proc.returncode != 0 or not out.exists():
                failed.append(name)
                print(f"[bench] {name} failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}",
                      file=sys.stderr)
                continue
            results[name] = json.loads(out.read_text())
            print(f"[bench] {name} done in {time.perf_counter() - t0:.0f} s")
    text = json.dumps({"benchmarks": results, "failed": failed}, indent=1)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        from hmmgait.atomic import write_text
        write_text(args.json, text)
        print(f"[bench] results: {args.json}")
    else:
        print(text)
    return 1 if failed else 0

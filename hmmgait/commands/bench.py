"""``hmmgait bench [--quick] [--json FILE]``: every benchmark of
:mod:`hmmgait.bench`, merged into one flat record of figures.

Each module's ``run(quick)`` returns a flat dict (units in the key names);
speed figures are ratios against a baseline timed in the same run, because
these machines are shared.  A module that fails is reported and its keys
are missing; the exit code is then 1.
"""
from __future__ import annotations

import json
import platform
import time

MODULES = ("front_end", "pipeline", "kernels", "particle", "train", "synth", "memory", "people",
           "cadence", "collection")
# names the issues use for groups of figures: --only decode,batch
ALIASES = {"decode": ("pipeline", "collection"), "batch": ("kernels",)}


def add_arguments(p):
    p.add_argument("--quick", action="store_true",
                   help="short runs (about a minute); memory runs are skipped (null)")
    p.add_argument("--json", help="write the figures here")
    p.add_argument("--only", help=f"comma-separated benchmarks ({', '.join(MODULES)}; "
                                  f"decode = pipeline,collection; batch = kernels)")
    p.add_argument("--list", action="store_true", help="list the benchmarks and exit")


def _run_module(name: str, quick: bool) -> dict:
    import importlib

    return importlib.import_module(f"hmmgait.bench.{name}").run(quick)


def machine() -> dict:
    import os

    import numpy as np

    info = {"machine.platform": platform.platform(), "machine.processor": platform.processor()
            or platform.machine(), "machine.cpus": os.cpu_count(),
            "machine.python": platform.python_version(), "machine.numpy": np.__version__}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    info["machine.cpu_model"] = line.split(":", 1)[1].strip()
                    break
        with open("/proc/loadavg") as f:
            info["machine.load_average_1min"] = float(f.read().split()[0])
    except OSError:
        pass
    return info


def run(args) -> int:
    if args.list:
        for name in MODULES:
            print(name)
        return 0
    if args.json:
        from hmmgait.commands._checks import output_file

        output_file(args.json, "--json")    # before minutes of benchmarks, not after
    names = list(MODULES)
    if args.only:
        names = [n.strip() for n in args.only.split(",") if n.strip()]
        names = list(dict.fromkeys(m for n in names for m in ALIASES.get(n, (n,))))
        unknown = [n for n in names if n not in MODULES]
        if unknown:
            raise ValueError(f"--only: unknown benchmark(s) {', '.join(unknown)}; available: "
                             f"{', '.join(MODULES)}")
    figures = {"bench.quick": bool(args.quick), **machine()}
    failed = []
    for name in names:
        print(f"[bench] {name} …", flush=True)
        t0 = time.perf_counter()
        try:
            got = _run_module(name, args.quick)
        except Exception as exc:            # one broken benchmark must not hide the others
            failed.append(name)
            figures[f"{name}.error"] = f"{type(exc).__name__}: {exc}"
            print(f"[bench] {name} failed: {exc}", flush=True)
            continue
        figures.update(got)
        figures[f"bench.{name}.seconds"] = time.perf_counter() - t0
        print(f"[bench] {name} done in {time.perf_counter() - t0:.0f} s", flush=True)
    figures["bench.failed"] = failed
    text = json.dumps(figures, indent=1)
    if args.json:
        from pathlib import Path

        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        from hmmgait.util.atomic import write_text
        write_text(args.json, text + "\n")
        print(f"[bench] figures: {args.json}")
    else:
        print(text)
    return 1 if failed else 0

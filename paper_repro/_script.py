"""What the table scripts share: their arguments, one table through the sweep, its outputs."""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

from paper_repro import cells as C


def table_main(table: str, doc: str, argv=None) -> int:
    """``python -m paper_repro.tableN``: run one table's cells, print its Markdown,
    write ``<out>/<tableN>.json`` and ``.md``."""
    from hmmgait.errors import HmmgaitError
    from hmmgait.sweep.args import add_sweep_arguments, sweep_arguments
    from hmmgait.util.atomic import write_text
    from paper_repro.markdown import table_markdown
    from paper_repro.run import sweep_rows

    p = argparse.ArgumentParser(description=doc.strip().splitlines()[0])
    add_sweep_arguments(p)
    p.add_argument("--quick", action="store_true", help="one seed, 40 frames per cell")
    p.add_argument("--out", default="hmmgait-repro", help="output folder")
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    try:
        sweep = sweep_arguments(a)
        rows, absent, runner = sweep_rows([table], quick=a.quick, seeds=sweep["seeds"],
                                          workers=sweep["workers"], dask=sweep["dask"],
                                          progress=not a.no_progress)
    except HmmgaitError as exc:
        raise SystemExit(f"{Path(sys.argv[0]).name}: error: {exc}")
    md = table_markdown(rows, table, C.soft_decoders())
    name = {t: f"table{i}" for i, t in enumerate(C.TABLES, 1)}[table]
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / f"{name}.json", json.dumps({"rows": rows, "absent": absent,
                                                 "runner": runner}, indent=1))
    write_text(out / f"{name}.md", md + "\n")
    print(md)
    return 0

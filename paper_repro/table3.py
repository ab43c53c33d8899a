"""Table 3: scenario 2 at 10–40 m, perspective-distorted (pd) vs corrected (pc), C64 vs DCS.

Rows: 10 m without correction ("none", 787 frames), then 20, 30 and 40 m
(784, 810, 817 frames) with perspective correction off (pd) and on (pc),
e_pose and e_view with TE, every decoder, mean ± sd over the seeds.

``python -m paper_repro.table3 [--quick] [--seeds 0,1,2] [--workers N | --dask ADDR] [--out DIR]``
"""
import sys

from paper_repro.cells import TABLES

TABLE = TABLES[2]


def main(argv=None) -> int:
    from paper_repro._script import table_main
    return table_main(TABLE, __doc__, argv)


if __name__ == "__main__":
    sys.exit(main())

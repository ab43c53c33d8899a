"""Table 1: C64 vs DCS (and every soft decoder) with HOG features, e_pose and e_view with TE.

Rows: mobo (35 frames), humaneva (130), s1 (250, h 2 m), s2 (h 10 m, 787
frames: the paper's Table 1 says 784, its Tables 2 and 3 say 787; one cell
for all three) and s3 (1652), each the mean ± sd over the seeds.

``python -m paper_repro.table1 [--quick] [--seeds 0,1,2] [--workers N | --dask ADDR] [--out DIR]``
"""
import sys

from paper_repro.cells import TABLES

TABLE = TABLES[0]


def main(argv=None) -> int:
    from paper_repro._script import table_main
    return table_main(TABLE, __doc__, argv)


if __name__ == "__main__":
    sys.exit(main())

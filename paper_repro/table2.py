"""Table 2: HOG vs CNN features under DCS (and every soft decoder), with and without TE.

Rows: s1, s2 (787 frames) and s3, each with transitional errors counted
(TE) and forgiven (no TE).  The CNN column uses the default CNN bank
(hmmgait's small CNN trained on the ``train`` preset's RGB crops, trained
into the cache on first use: about 15 minutes on two shared cores);
``--quick`` leaves the column out, saying why, unless that bank is cached.

``python -m paper_repro.table2 [--quick] [--seeds 0,1,2] [--workers N | --dask ADDR] [--out DIR]``
"""
import sys

from paper_repro.cells import TABLES

TABLE = TABLES[1]


def main(argv=None) -> int:
    from paper_repro._script import table_main
    return table_main(TABLE, __doc__, argv)


if __name__ == "__main__":
    sys.exit(main())

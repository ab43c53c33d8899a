"""Figure: mean error per true pose and per true view (the paper's bar figures).

For s1, s2 and s3: C64, DCS and the best soft decoder, error % of the
frames of each true pose P1..P8 (top) and view V1..V8 (bottom), mean over
the run's seeds with ± sd error bars (transitional errors included).

``python -m paper_repro.fig_errors [--from results/repro.json] [--out PNG]``
"""
from __future__ import annotations

import sys
import warnings

import numpy as np

from paper_repro.decodings import per_class_errors
from paper_repro.figures import TITLES, decoded_from_args, figure_args, plt, save

ORDER = ("s1", "s2", "s3")
COLORS = {"c64": "tab:gray", "dcs": "tab:orange"}


def draw(decoded, path):
    p = plt()
    cols = [s for s in ORDER if s in decoded]
    fig, axes = p.subplots(2, len(cols), figsize=(5 * len(cols), 7), squeeze=False)
    for j, s in enumerate(cols):
        names = decoded[s]["names"]
        w = 0.8 / len(names)
        for i, kind in enumerate(("pose", "view")):
            ax = axes[i, j]
            for k, name in enumerate(names):
                e = per_class_errors(decoded[s]["decoded"], name, kind)
                with warnings.catch_warnings():   # a class absent from every seed: NaN
                    warnings.simplefilter("ignore", RuntimeWarning)
                    mean = np.nanmean(e, 0)
                    sd = np.nanstd(e, 0, ddof=1) if e.shape[0] > 1 else np.zeros(e.shape[1])
                x = np.arange(8) + (k - (len(names) - 1) / 2) * w
                ax.bar(x, np.nan_to_num(mean), w, yerr=np.nan_to_num(sd), capsize=2,
                       color=COLORS.get(name, "tab:green"), label=name)
            ax.set_xticks(range(8))
            ax.set_xticklabels([f"{kind[0].upper()}{c}" for c in range(1, 9)])
            ax.set_ylim(0, 100)
            ax.set_ylabel(f"error % per true {kind}")
            n = len(decoded[s]["decoded"])
            ax.set_title(f"{TITLES[s]} ({n} seed{'s' if n > 1 else ''})", fontsize=9)
            if i == 0 and j == 0:
                ax.legend(fontsize=8)
    fig.suptitle("Mean error per pose and per view (± sd over seeds)")
    fig.tight_layout()
    return save(fig, path)


def main(argv=None) -> int:
    args = figure_args(__doc__, "per_pose_view_errors.png").parse_args(argv)
    print(draw(decoded_from_args(args), args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Figure: viewpoint confusion matrices of s1, s2 and s3 (DCS and the best soft decoder).

Rows of each matrix = true view V1..V8, columns = estimate, normalised per
row (percent), counts summed over the run's seeds; missing frames left out.

``python -m paper_repro.fig_confusions [--from results/repro.json] [--out PNG]``
"""
from __future__ import annotations

import sys

import numpy as np

from paper_repro.decodings import view_confusions
from paper_repro.figures import TITLES, decoded_from_args, figure_args, plt, save

ORDER = ("s1", "s2", "s3")


def draw(decoded, path):
    p = plt()
    cols = [s for s in ORDER if s in decoded]
    fig, axes = p.subplots(2, len(cols), figsize=(4.2 * len(cols), 8), squeeze=False)
    for j, s in enumerate(cols):
        for i, name in enumerate(("dcs", decoded[s]["names"][-1])):
            c = view_confusions(decoded[s]["decoded"], name)
            tot = c.sum(1, keepdims=True)
            with np.errstate(invalid="ignore", divide="ignore"):
                pct = np.where(tot > 0, 100 * c / np.maximum(tot, 1), np.nan)
            ax = axes[i, j]
            ax.imshow(np.nan_to_num(pct), vmin=0, vmax=100, cmap="Blues")
            for a in range(8):
                for b in range(8):
                    if tot[a, 0] > 0 and c[a, b] > 0:
                        ax.text(b, a, f"{pct[a, b]:.0f}", ha="center", va="center", fontsize=6,
                                color="w" if pct[a, b] > 60 else "k")
            ax.set_xticks(range(8))
            ax.set_xticklabels([f"V{v}" for v in range(1, 9)], fontsize=7)
            ax.set_yticks(range(8))
            ax.set_yticklabels([f"V{v}" for v in range(1, 9)], fontsize=7)
            ax.set_xlabel("estimated view")
            ax.set_ylabel("true view")
            n = len(decoded[s]["decoded"])
            ax.set_title(f"{TITLES[s]}\n{name} ({n} seed{'s' if n > 1 else ''}, {int(c.sum())} frames)",
                         fontsize=9)
    fig.suptitle("Viewpoint confusion (row %, rows = truth)")
    fig.tight_layout()
    return save(fig, path)


def main(argv=None) -> int:
    args = figure_args(__doc__, "view_confusions.png").parse_args(argv)
    print(draw(decoded_from_args(args), args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``hmmgait convert``: published AlexNet weights → hmmgait's CNN weight file.

    hmmgait convert SOURCE --out FILE.npz [--layout auto|torchvision|caffe|caffe-tf]
                    [--allow-pickle]

SOURCE is a torchvision ``alexnet`` state_dict (.pth, or saved as .npz), Caffe
``bvlc_alexnet`` blobs saved as .npz by layer name, or the TensorFlow port's
``bvlc_alexnet.npy`` (a pickled dict: needs ``--allow-pickle``).  The file
written is the .npz layout documented in :mod:`hmmgait.vision.cnn`, for
``hmmgait train --features cnn --cnn-weights FILE.npz``; see
:mod:`hmmgait.vision.cnn_convert` for the layouts.
"""
from __future__ import annotations

from pathlib import Path

from hmmgait.commands._checks import output_file
from hmmgait.errors import HmmgaitError


def add_arguments(p) -> None:
    from hmmgait.vision.cnn_convert import LAYOUTS
    p.add_argument("source", metavar="SOURCE", help="published AlexNet weights (.npz, .pth, .npy)")
    p.add_argument("--out", required=True, metavar="FILE.npz", help="hmmgait weight file to write")
    p.add_argument("--layout", choices=("auto",) + LAYOUTS, default="auto",
                   help="source layout (default: detected from the key names)")
    p.add_argument("--allow-pickle", action="store_true",
                   help="allow a pickled .npy dictionary (bvlc_alexnet.npy); only for files "
                        "you trust")


def run(args) -> int:
    from hmmgait.vision.cnn_convert import convert_file

    src = Path(args.source)
    if not src.is_file():
        raise HmmgaitError(f"SOURCE {src}: no such file")
    if not str(args.out).endswith(".npz"):
        raise HmmgaitError(f"--out must name an .npz file, got {args.out}")
    output_file(args.out, "--out")
    arrays = convert_file(src, args.out, args.layout, args.allow_pickle)
    n = sum(int(v.size) for k, v in arrays.items() if k.endswith((".weight", ".bias")))
    print(f"wrote {args.out}: {arrays['arch']} (conv1…conv5, fc6, fc7; {n / 1e6:.1f} M "
          f"parameters)")
    return 0

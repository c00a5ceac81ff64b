"""``prtkit bake --device cpu|cuda``: the ray tracer of a bake (docs/gpu.md).

``cpu`` is Embree on the CPU's cores (the default); ``cuda`` (or ``cuda:N``)
traces with NVIDIA Warp on a CUDA GPU; ``warp-cpu`` is Warp's CPU backend (for
checks without a GPU).  The estimator is the same, so results agree with the
CPU bake statistically (ray by ray but for float32 edge cases), not bit for bit.
A thin layer over ``BakeOptions.device`` (:func:`prtkit.geometry.warp_raycast.make_ray_scene`).
"""

from __future__ import annotations

import argparse


def _device(text: str) -> str:
    from ..geometry.warp_raycast import check_device

    try:
        return check_device(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--device: expected cpu, cuda, cuda:N or warp-cpu, got {text!r}") from None


def add_device_args(p) -> None:
    """Add ``--device`` to the ``bake`` parser."""
    p.add_argument(
        "--device",
        type=_device,
        default="cpu",
        metavar="DEVICE",
        help="ray tracer: cpu (Embree, default), cuda or cuda:N (NVIDIA Warp on a GPU), "
        "warp-cpu (Warp on the CPU, for checks); docs/gpu.md",
    )


def apply_device(args, opt):
    """``opt`` (BakeOptions) with the tracer ``--device`` chose; ``--json`` gets ``tracer``: ``embree/prtkit-loops``
    (prtkit's compiled ray loops), ``embree/embreex`` (without them: the same bytes, slower) or ``warp/DEVICE``."""
    from .summary import note

    opt.device = args.device
    if args.device in (None, "cpu"):
        from ..geometry.embree_loops import backend

        note(args, tracer=f"embree/{backend()}")
    else:
        note(args, tracer=f"warp/{args.device}")
    return opt

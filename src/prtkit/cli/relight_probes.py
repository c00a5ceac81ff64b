"""``prtkit relight PROBES.npz --light L -o OUT.npz|.json``: the incident SH of every probe (docs/probes.md).

``cmd_relight`` hands a probe grid over to :func:`run_probe_relight`: the kind's ``relight`` reads
``rotate`` and refuses the surface bakes' parameters (``--view``, ``--set``, the wavelet light's), and
:func:`prtkit.kinds.probes.save_probe_light` writes the result.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..errors import PrtkitError
from ._args import light_files
from .relight_deform import refuse_deform
from .summary import note


def run_probe_relight(args, kind) -> int:
    from ..io.atomic import check_output
    from ..kinds.probes import save_probe_light
    from ..kinds.probes.relight import LIGHT_SUFFIXES

    refuse_deform(args)
    out = Path(args.output)
    if out.suffix.lower() not in LIGHT_SUFFIXES:
        raise PrtkitError(f"{out}: a probe grid relights to the incident SH per probe, .npz or .json")
    check_output(out, [args.baked, *light_files(args.light)])
    bake = kind.load(Path(args.baked))
    params = dict(eye=args.view, set_name=args.set_name, terms=args.terms, weighting=args.weighting)
    incident = kind.relight(bake, args.light, rotate=args.rotate, **params)
    if not np.all(np.isfinite(incident)):
        raise PrtkitError(f"{args.light}: the light gives NaN or Inf incident light")
    save_probe_light(out, bake, incident, {"bake": Path(args.baked).name, "light": Path(str(args.light)).name})
    note(args, probes=bake.n_probes)
    if not args.quiet:
        dc = incident[bake.valid, 0].mean(0) if bake.valid.any() else np.zeros(3)
        print(
            f"wrote {out} ({bake.n_probes} probes, mean incident DC {', '.join(f'{x:.3g}' for x in dc)})",
            file=sys.stderr,
        )
    return 0

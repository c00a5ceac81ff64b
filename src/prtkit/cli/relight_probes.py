"""``prtkit relight PROBES.npz --light L -o OUT.npz|.json``: the incident SH of every probe (docs/probes.md).

``cmd_relight`` hands a probe grid over to :func:`run_probe_relight`: the kind's ``relight`` reads
``rotate`` and refuses the surface bakes' parameters (``--view``, ``--set``, the wavelet light's), and
:func:`prtkit.kinds.probes.save_probe_light` writes the result (``OUT.engine.json``: the engine layout and its
``.engine.bin``, ``kinds.probes.export``; ``OUT.three.json``: a ``SphericalHarmonics3`` per probe,
``runtimes.engines.probe_grid``).
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import PrtkitError
from ._args import light_files
from .relight_deform import refuse_deform
from .summary import note


def run_probe_relight(args, kind) -> int:
    import numpy as np

    from ..io.atomic import check_output
    from ..kinds.probes import save_probe_light
    from ..kinds.probes.export import ENGINE_SUFFIX, buffer_path, save_probe_engine
    from ..kinds.probes.relight import LIGHT_SUFFIXES
    from ..runtimes.engines.probe_grid import THREE_SUFFIX, save_three_probe_grid

    refuse_deform(args)
    out = Path(args.output)
    if out.suffix.lower() not in LIGHT_SUFFIXES:
        raise PrtkitError(
            f"{out}: a probe grid relights to the incident SH per probe: .npz, .json, "
            f"X{ENGINE_SUFFIX} (+ .bin, for engines) or X{THREE_SUFFIX} (three.js)"
        )
    name = out.name.lower()
    form = "engine" if name.endswith(ENGINE_SUFFIX) else "three" if name.endswith(THREE_SUFFIX) else "prtkit"
    check_output(out, [args.baked, *light_files(args.light)])
    if form == "engine":
        check_output(buffer_path(out), [args.baked, *light_files(args.light)])
    bake = kind.load(Path(args.baked))
    params = dict(eye=args.view, set_name=args.set_name, terms=args.terms, weighting=args.weighting)
    incident = kind.relight(bake, args.light, rotate=args.rotate, **params)
    if not np.all(np.isfinite(incident)):
        raise PrtkitError(f"{args.light}: the light gives NaN or Inf incident light")
    source = {"bake": Path(args.baked).name, "light": Path(str(args.light)).name}
    if form == "engine":  # docs/probes.md, "Engine layout"
        save_probe_engine(out, bake, incident, source)
    elif form == "three":
        save_three_probe_grid(out, bake, incident, source)
    else:
        save_probe_light(out, bake, incident, source)
    note(args, probes=bake.n_probes)
    if not args.quiet:
        dc = incident[bake.valid, 0].mean(0) if bake.valid.any() else np.zeros(3)
        print(
            f"wrote {out}{f' and {buffer_path(out).name}' if form == 'engine' else ''} ({bake.n_probes} probes, "
            f"mean incident DC {', '.join(f'{x:.3g}' for x in dc)})",
            file=sys.stderr,
        )
    return 0

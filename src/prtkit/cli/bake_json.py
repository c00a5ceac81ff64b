"""``prtkit bake --json`` and the batch's summary line (``cmd_bake`` hands them over; :mod:`prtkit.cli.summary`).

The JSON object of every bake: ``outputs``, ``meshes``, ``baked``, ``skipped``, ``failed``, ``errors`` (the
failed meshes' one-line errors), ``vertices`` (baked, summed over a batch), ``seconds``, ``kind`` (``sh``,
``wavelet``, ``texture``), ``tracer`` (``embree/prtkit-loops``, ``embree/embreex`` or ``warp/DEVICE``: what cast the
rays); a texture bake also ``texels`` and ``texture_size``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .summary import note


def fill_bake(args, report: dict) -> None:
    """The counts of a one-mesh bake, read back from its output once it exists (a batch noted its own)."""
    if "meshes" in report:
        return
    out = Path(args.output)
    report.update(meshes=1, baked=1, skipped=0, failed=0, errors=[])
    if args.format == "pifu":  # DIR/bounce/bounce0.txt, one row per vertex
        from ..kinds.sh.pifu import pifu_files

        files = pifu_files(out)
        report.update(outputs=[str(f) for f in files], kind="sh")
        with open(files[0], "rb") as f:
            report["vertices"] = sum(1 for line in f if line.strip())
        return
    report["outputs"] = [str(out)]
    from ..kinds.registry import kind_of

    kind = kind_of(out)
    bake = kind.load(out)
    report.update(kind=kind.name, vertices=int(bake.n_vertices))
    if kind.name == "texture":
        report.update(texels=int(bake.n_texels), texture_size=[int(s) for s in bake.texture_size])


def batch_summary(args, results, seconds: float) -> int:
    """The batch's last line (or its JSON numbers); exit status 1 if any mesh failed."""
    failed = sum(not r.ok for r in results)
    skipped = sum(r.status == "skipped" for r in results)
    baked = [r for r in results if r.status == "baked"]
    note(
        args,
        outputs=[str(r.output) for r in baked],
        kind=args.basis,
        meshes=len(results),
        baked=len(baked),
        skipped=skipped,
        failed=failed,
        errors=[str(r.error) for r in results if not r.ok],
        vertices=sum(r.vertices for r in baked),
    )
    if not args.quiet:
        print(
            f"baked {len(results) - failed - skipped} of {len(results)} meshes in {seconds:.1f} s "
            f"({skipped} skipped, {failed} failed)",
            file=sys.stderr,
        )
    return 1 if failed else 0

"""Write the LDPRT demo asset: a bumpy tube that bends, as a skinned, animated .glb (docs/ldprt.md).

    python tools/ldprt_demo.py OUT.glb

The tube, its joint chain and its animation come from
:func:`prtkit.kinds.ldprt.skin_files.bending_tube` (procedural, no third-party data).
"""

from __future__ import annotations

import sys

from prtkit.kinds.ldprt.skin_files import bending_tube, save_skinned_mesh


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python tools/ldprt_demo.py OUT.glb", file=sys.stderr)
        return 2
    positions, faces, skin = bending_tube(rings=48, around=32)
    save_skinned_mesh(argv[0], positions, faces, skin)
    print(f"wrote {argv[0]} ({len(positions)} vertices, {len(skin.parents)} joints, {skin.times[-1]:g} s loop)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

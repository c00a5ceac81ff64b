"""Shared command line of the test-vector writers (make_sh_vectors.py, make_cpca_vectors.py).

The scripts run as ``python tools/NAME.py``, which puts this folder on sys.path.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from prtkit.io.atomic import atomic_write_bytes


def vectors_main(description: str, default_out: Path, build, summary, argv=None) -> int:
    """Parse -o/--seed, write ``build(seed)`` as compact JSON atomically, print ``summary(doc)``."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("-o", "--output", default=str(default_out), help="JSON to write (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    doc = build(args.seed)
    atomic_write_bytes(out, (json.dumps(doc, separators=(",", ":")) + "\n").encode("utf-8"))
    print(f"wrote {out} ({summary(doc)})")
    return 0

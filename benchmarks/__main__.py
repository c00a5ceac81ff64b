"""`make bench`: run every benchmark module's run() and print their reports.

Benchmarks report ratios measured side by side in one run (these machines are
noisy); none of this is asserted in tests.  Results are also written as JSON.
"""

from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
import sys
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks")
    ap.add_argument("--out", type=Path, default=Path("out/bench"))
    ap.add_argument("only", nargs="*", help="benchmark module names (bench_*) to run; default all")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    here = Path(__file__).parent
    names = sorted(m.name for m in pkgutil.iter_modules([str(here)]) if m.name.startswith("bench_"))
    if args.only:
        names = [n for n in names if n in args.only or n.removeprefix("bench_") in args.only]
    results = {}
    for name in names:
        print(f"== {name}", flush=True)
        mod = importlib.import_module(f"benchmarks.{name}")
        results[name] = mod.run()
    path = args.out / "results.json"
    path.write_text(json.dumps(results, indent=2, default=float))
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``python -m prtkit``: the prtkit command."""

import sys

try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C before main() has installed its signal handlers
    print("prtkit: interrupted", file=sys.stderr)
    sys.exit(130)

sys.exit(main())

"""``python -m mavsurv``: the same as the ``mavsurv`` command."""

import sys

try:
    from mavsurv.cli import run
except KeyboardInterrupt:  # Ctrl-C while the CLI itself is still being imported
    sys.stderr.write("mavsurv: interrupted\n")
    sys.exit(130)

run()

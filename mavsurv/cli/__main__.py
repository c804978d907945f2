"""``python -m mavsurv.cli``: the same as the ``mavsurv`` console script."""

from mavsurv.cli import run

run()

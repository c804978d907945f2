"""``python -m mavsurv.cli``: the same as the ``mavsurv`` console script."""

from mavsurv.cli import main

main(prog_name="mavsurv")

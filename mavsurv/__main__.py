"""``python -m mavsurv``: the same as the ``mavsurv`` command."""

from mavsurv.cli import main

main(prog_name="mavsurv")

"""`python -m hexgait.cli`: the same as `hexgait`."""

from hexgait.cli import main

main()

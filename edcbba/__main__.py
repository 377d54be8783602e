"""``python -m edcbba``: the command line."""

from edcbba.cli import main

main()

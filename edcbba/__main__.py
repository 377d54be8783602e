"""``python -m edcbba``: the command line (the one module of edcbba that imports it)."""

from edcbba_cli.app import main

main()

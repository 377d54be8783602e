"""``python -m edcbba_cli``: the command line."""

from edcbba_cli.app import main

main()

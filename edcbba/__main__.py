from edcbba.cli import main

main()

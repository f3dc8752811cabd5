"""`python -m scaractl`: the command line."""
from scaractl.cli.main import main

main()

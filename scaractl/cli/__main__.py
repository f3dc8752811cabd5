"""`python -m scaractl.cli.main`: the command line."""
from scaractl.cli.main import main

main()

"""`python -m jaxship`: the same as the `jaxship` command (and `python -m jaxship.cli`)."""

import sys

from jaxship.cli import main

if __name__ == "__main__":
    sys.exit(main())

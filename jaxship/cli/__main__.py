"""`python -m jaxship.cli`: the same as the `jaxship` command."""

import sys

from jaxship.cli import main

sys.exit(main())

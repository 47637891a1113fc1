"""`python -m leader SCENARIO …` is `tandem leader SCENARIO …`."""

import sys

from deploy.cli import main

sys.exit(main(["leader", *sys.argv[1:]]))

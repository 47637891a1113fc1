"""`python -m simhost SCENARIO …` is `tandem simhost SCENARIO …`."""

import sys

from deploy.cli import main

sys.exit(main(["simhost", *sys.argv[1:]]))

"""`python -m follower SCENARIO …` is `tandem follower SCENARIO …`."""

import sys

from deploy.cli import main

sys.exit(main(["follower", *sys.argv[1:]]))

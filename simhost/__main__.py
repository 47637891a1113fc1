"""`python -m simhost SCENARIO …` runs the world (today the LIPM world: `tandem plant`)."""

import sys

from deploy.cli import main

sys.exit(main(["plant", *sys.argv[1:]]))

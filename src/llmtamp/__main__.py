"""`python -m llmtamp`: the same command line as the `llmtamp` script."""

import sys

from llmtamp.cli import main

sys.exit(main())

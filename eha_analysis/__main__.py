"""``python -m eha_analysis``: the command line (:mod:`eha_analysis.cli`), as ``eha-analysis``."""

import sys

from eha_analysis.cli import main

if __name__ == "__main__":
    sys.exit(main())

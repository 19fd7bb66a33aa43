#!/usr/bin/python3
"""The reproduction scorecard (results/SCORECARD.md) from the outputs of summarized sweeps.
Usage, options and code: tools/demtools/scorecard.py (`scorecard.py --help`)."""
import sys

from demtools.scorecard import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

#!/usr/bin/python3
"""The paper's figures (Figs 4-17 of the seed paper) from dem_triaxial outputs.
Usage, options and code: tools/demtools/figures.py (`figures.py --help`)."""
import sys

from demtools.figures import main

if __name__ == "__main__":
    sys.exit(main(sys.argv))

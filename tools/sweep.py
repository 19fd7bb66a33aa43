#!/usr/bin/python3
"""Parameter sweeps of dem_triaxial as batch jobs: expand, status, summarize, runs.
Usage, options and code: tools/demtools/sweep.py (`sweep.py --help`)."""
import sys

from demtools.sweep import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

#!/usr/bin/python3
"""Figures of a dem_calibrate report folder (curves, residuals, candidate effects).
Usage, options and code: tools/demtools/report_plots.py (`calib_report.py --help`)."""
import sys

from demtools.report_plots import main

if __name__ == "__main__":
    sys.exit(main())

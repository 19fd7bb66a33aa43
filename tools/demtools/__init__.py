"""The Python tools of the project as one package: the readers of dem_triaxial outputs and sweep
folders (readers), the code of tools/sweep.py (sweep, sweep_runs, sweep_summary), tools/figures.py
(figures, figures_data), tools/scorecard.py (scorecard, scorecard_stats) and tools/calib_report.py
(report_plots), and the Markdown writer of the report tools (report). The scripts in tools/ are its
command-line entry points; docs/development.md says how a script imports it and how its tests run."""

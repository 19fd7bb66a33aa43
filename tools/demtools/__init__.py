"""The Python tools of the project as one package: readers of dem_triaxial outputs and sweep folders
(readers), the sweep commands' logic (sweep_runs, sweep_summary), the paper's figures
(figures_data), the scorecard's statistics (scorecard_stats) and the Markdown report writer
(report). The scripts in tools/ are its command-line entry points; docs/development.md says how a
script imports it and how its tests run."""

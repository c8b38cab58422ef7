"""Files and reports of runs, above the mechanisms: CSV time series, plots, HTML reports.

Mechanisms compute and return records; this package writes them (through :mod:`rehabkit.io`),
with :mod:`rehabkit.viz` drawing the figures.
"""

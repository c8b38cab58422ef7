"""Files and reports of runs, above the mechanisms and the records: CSV time series, plots, HTML and PDF reports.

Mechanisms compute and return records; this package writes them (through :mod:`rehabkit.io`),
with :mod:`rehabkit.viz` drawing the figures. Modules: :mod:`.html` (a self-contained HTML page),
:mod:`.ankle_session` (an ankle therapy session), :mod:`.biped_run` (a biped run), :mod:`.progress` (a patient's
progress across their stored sessions), :mod:`.studies` (the design studies' pages and files), :mod:`.assessment`
(an assessment's report).

Examples
--------
>>> import pkgutil
>>> import rehabkit.reports
>>> sorted(m.name for m in pkgutil.iter_modules(rehabkit.reports.__path__))
['ankle_session', 'assessment', 'biped_run', 'html', 'progress', 'studies']
"""

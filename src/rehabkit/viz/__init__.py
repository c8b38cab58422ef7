"""Plots, animations and 3D scenes (matplotlib with the Agg backend).

Modules: :mod:`.biped` (a biped run's plots and stick-figure GIF), :mod:`.therapy` (an ankle
closed-loop run), :mod:`.singularity` (the ankle's singularity maps), :mod:`.multibody` (frames
of the ankle's MuJoCo scene), :mod:`.shoulder` (the shoulder mechanism in 3D, PNG and HTML), :mod:`.progress` (a
patient's progress across sessions), :mod:`.design` (a design study's Pareto front, interactive HTML),
:mod:`.assessment` (an assessment's torque-angle curves and stretch reflex).
Every function writes its files atomically and returns their paths; importing a module imports
no plotting library.

Examples
--------
>>> import pkgutil
>>> import rehabkit.viz
>>> sorted(m.name for m in pkgutil.iter_modules(rehabkit.viz.__path__) if not m.name.startswith('_'))
['assessment', 'biped', 'design', 'multibody', 'progress', 'shoulder', 'singularity', 'therapy']
"""

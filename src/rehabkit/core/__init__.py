"""Mathematics with no mechanism in it: screws, rotations, and the compiled helpers every kernel shares.

Modules: :mod:`.screws` (Plücker coordinates, Klein form, Lie product), :mod:`.rotations` (elementary
rotations, angle-rate maps), :mod:`.lazy` (modules imported on first use), and the compiled
``_kernels`` (cross and dot products, finiteness) and ``_polynomial_kernels`` (polynomial arithmetic for
dialytic elimination). Importing the package imports none of them.
"""

"""Controllers and observers: backstepping, extended state observers, PD with gravity compensation, and the
admittance law of the active therapy modes."""

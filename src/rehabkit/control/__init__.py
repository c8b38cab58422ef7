"""Controllers and observers: backstepping, extended state observers, PD with gravity compensation."""

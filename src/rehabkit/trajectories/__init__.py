"""Reference trajectories: rest-to-rest profiles, polynomials, therapy programmes, gait."""

"""The reference mechanisms: the ankle rehabilitator, the biped, the shoulder prosthesis."""

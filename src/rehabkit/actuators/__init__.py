"""Actuators: lead screws, DC motors, gearboxes and the datasheet catalogue."""

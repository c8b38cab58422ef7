"""rehabkit: analysis, synthesis, control and simulation of rehabilitation robots."""

__version__ = "0.1.0"

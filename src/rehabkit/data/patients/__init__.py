"""Simulated patients that ship with rehabkit (TOML, human units in the keys): normal, stiff, spastic."""

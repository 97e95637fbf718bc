"""The project's units (mm, s, g; forces in µN) and their one conversion factor: chamber
volumes are reported in mL."""

#: Cubic millimetres per millilitre.
MM3_PER_ML = 1000.0

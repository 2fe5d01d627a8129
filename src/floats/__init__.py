"""floats: Fuzzy Logic Operated AuTonomous Sailboat.

Type-1 versus interval type-2 fuzzy rudder control of a Tracksail-faithful sailing boat in noisy
wind, with the study's experiment rig and report. See README.md and docs/design.md.
"""

__version__ = "0.1.0"

"""cardiokin: kinematic simulation of the beating heart (Ijiri et al., PLoS ONE 2012).

Units throughout: millimetres, seconds, grams (density g/mm³, forces µN).
"""

__version__ = "0.1.0"

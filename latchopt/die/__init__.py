"""A die of latching sensors (issue 23): threshold ladders over a die's fabrication scatter.

:mod:`.spec` reads a ladder spec and writes each level's problem and run specs (one robust
search per level, by the existing optimiser); :mod:`.check` assembles the die-level front
from the levels' archives and checks the chosen die with the bias shared by its sensors.
"""

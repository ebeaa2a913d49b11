"""Defaults of the processing that the command line shows in its help (a module without
numpy, so that ``fdlab --help`` stays quick)."""

#: default number of whole excitation periods per block (the paper records 25)
PERIODS_PER_BLOCK = 25

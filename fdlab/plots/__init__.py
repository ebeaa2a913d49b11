"""Plots as :class:`matplotlib.figure.Figure` objects (no pyplot, no backend chosen on
import: importing them leaves a notebook's backend as it was). Imported only where
figures are made."""

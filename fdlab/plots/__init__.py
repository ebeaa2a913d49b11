"""Plots (matplotlib, Agg backend). Imported only where figures are made."""

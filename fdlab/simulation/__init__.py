"""Simulation: event-driven (exact stick) and stiff integrators, shooting, periodic solutions."""

from fdlab.simulation.periodic import PeriodicSolution, find_periodic_solution

__all__ = ["PeriodicSolution", "find_periodic_solution"]

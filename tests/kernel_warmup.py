"""Compile every numba kernel the test suite runs, then exit (not a test module).

``conftest.py`` starts this script in the background when a whole-suite run finds the
numba cache cold, so that the first compile (about 4 min of CPU on a 2-core machine)
runs on the second core while the tests that need no kernel run on the first. numba
caches each kernel as soon as it is compiled; the kernel tests, moved to the end of the
run, then load them from the cache.

One periodic solution and two short curves (one scene, and a scene per level) of each
law, free mass and spring-damper, reach every compiled entry point the suite calls
with the types it calls them with: after this script, running the kernel test files
added no file and no signature to the cache (checked by listing the cache folder with
its sizes before and after).
"""

from __future__ import annotations

import numpy as np

from fdlab.scene import build_scene
from fdlab.simulation import find_periodic_solution
from fdlab.simulation.curve import energy_curve
from fdlab.simulation.jit import dispatch, smoothlaws

#: the laws whose compiled paths the suite runs; viscous stick and tanh run compiled
#: only when Radau is asked for
LAWS = (
    ({"law": "coulomb", "fr": 0.5}, {}), ({"law": "coulomb", "fr": 0.5, "gamma": 0.8}, {}),
    ({"law": "stribeck", "fr": 0.5}, {}), ({"law": "stribeck-viscous", "fr": 0.5}, {}),
    ({"law": "arctan", "fr": 0.5}, {}), ({"law": "lugre", "fr": 0.5}, {}),
    ({"law": "viscous", "fr": 0.5}, {"method": "Radau"}),
    ({"law": "tanh", "fr": 0.5}, {"method": "Radau"}),
)


def main() -> None:
    dispatch.load()
    smoothlaws.load()
    levels = np.linspace(0.2, 0.8, 4)
    for friction, options in LAWS:
        for scene in ({}, {"k": 0.5, "c": 0.1}):
            sc = build_scene(scene, None, friction)
            find_periodic_solution(sc, **options)
            energy_curve(sc, levels, **options)
            energy_curve(sc.at_level, levels, **options)


if __name__ == "__main__":
    main()

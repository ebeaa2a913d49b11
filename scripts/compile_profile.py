"""What the first numba compile costs, kernel by kernel.

Runs a Coulomb curve (which compiles the set-valued kernels of a curve: the closed-form
and the numerical slip share the period map; a single solution's entry point adds its
own, see ``tests/kernel_warmup.py``), then an arctan curve (which compiles the Radau
IIA integrator and its dense output; every smooth law runs on that one compiled copy,
the law chosen at run time by an integer, so no other law compiles anything more), in an
empty ``NUMBA_CACHE_DIR`` of its own, and prints for each stage its CPU seconds and the
kernels that took longest to compile: exclusive seconds (a caller's time without that
of the kernels it compiled on the way) from numba's ``numba:compile`` events, and how
many times each was compiled (once per signature). ``x1`` is what the period map and
the shooting should show
(``tests/test_simulation_jit.py::test_the_period_map_and_the_shooting_are_compiled_once``).
Writing the cache files happens outside the events and is counted in the stage only.

    python scripts/compile_profile.py            # about 3 min CPU on a 2-core machine
    python scripts/compile_profile.py --top 40
"""

from __future__ import annotations

import argparse
import collections
import os
import subprocess
import sys
import tempfile
import time


def _profile(top: int) -> None:
    """The stages in this process (``NUMBA_CACHE_DIR`` set by :func:`main`)."""
    import numpy as np
    from numba.core import event

    from fdlab.scene import paper_scene
    from fdlab.simulation.curve import energy_curve
    from fdlab.simulation.jit import dispatch, smoothlaws

    stack: list[list] = []
    exclusive: collections.Counter = collections.Counter()
    count: collections.Counter = collections.Counter()

    class Listener(event.Listener):
        def on_start(self, ev):
            stack.append([ev.data["dispatcher"].py_func.__qualname__, time.process_time(), 0.0])

        def on_end(self, ev):
            name, t0, inner = stack.pop()
            spent = time.process_time() - t0
            exclusive[name] += spent - inner
            count[name] += 1
            if stack:
                stack[-1][2] += spent

    event.register("numba:compile", Listener())
    dispatch.load()
    smoothlaws.load()
    stages = [("set-valued kernels (Coulomb curve)", paper_scene("coulomb", 0.5), 2000),
              ("smooth-law integrator (arctan curve)", paper_scene("arctan", 0.5), 25)]
    for label, scene, n in stages:
        exclusive.clear()
        count.clear()
        t0 = time.process_time()
        table = energy_curve(scene, np.linspace(0.1, 0.9, n))
        spent = time.process_time() - t0
        print(f"{label}: {spent:.1f} s CPU ({int(table['converged'].sum())}/{n} converged)")
        for name, seconds in exclusive.most_common(top):
            print(f"  {seconds:7.1f} s  x{count[name]}  {name}")
        sys.stdout.flush()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--top", type=int, default=15, help="kernels listed per stage")
    ap.add_argument("--inside", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.inside:
        _profile(args.top)
        return 0
    with tempfile.TemporaryDirectory(prefix="fdlab-numba-cache-") as cache:
        # a process of its own: the empty cache must be set before numba is imported
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        return subprocess.call([sys.executable, __file__, "--inside", "--top", str(args.top)],
                               env=env)


if __name__ == "__main__":
    raise SystemExit(main())

"""python -m mech_solver.parallel: see mech_solver.parallel.cli."""

from .cli import main

main()

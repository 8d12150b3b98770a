"""costal: cost-aware active learning for autonomous robotic exploration.

The core of the package: surfaces, query policies, cost models, movers, Algorithm 1 in lockstep,
metrics and run records. See the README for a tour, and `costal.loop.run_lockstep` for Python use.
"""

__version__ = "0.1.0"

"""rover_sim: a wheeled rover on MuJoCo heightfields that measures what each move costs.

Importing this package does not import MuJoCo; the simulator modules do, when used.
"""

from rover_sim.scale import WorldScale

__all__ = ["WorldScale"]

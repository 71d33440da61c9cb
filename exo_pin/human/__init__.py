"""The wearer: OpenSim models, motions and ground reactions, and human inverse dynamics.

``osim`` reads an OpenSim 4 model into a Pinocchio model seen through OpenSim's coordinates.
Nothing is computed at import time.
"""

from exo_pin.human.osim import HumanCoordinate, HumanModel, PointLoad, load_osim

__all__ = ["HumanCoordinate", "HumanModel", "PointLoad", "load_osim"]

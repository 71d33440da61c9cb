"""exo-pin: closed-loop kinematics, driving torques and spring design of a passive
parallel-topology lower-limb exoskeleton, on Pinocchio and CasADi.

Nothing heavy is imported here; import the modules you need (``exo_pin.mechanism.model``,
``exo_pin.mechanism.kinematics`` …).
"""

__version__ = "0.1.0"

"""The rear chain's links as structural members: loads along them, stresses, deflection.

- :mod:`exo_pin.links.loads`: axial force ``N``, shear ``V`` and bending moment ``M`` along the
  rear strut ``l4``, the rear link ``l5`` and the CS cylinder and rod, from the pin reactions,
  the distributed weight and the distributed inertial load (rigid bodies, exact).
- :mod:`exo_pin.links.sections`: the round tube, its stresses, Euler buckling and the
  Euler–Bernoulli pinned–pinned deflection.
- :mod:`exo_pin.links.flexible`: ``l4`` and ``l5`` as assumed-modes flexible beams inside the
  closed-chain dynamics; the change of the wearer's torques against the rigid model.
"""

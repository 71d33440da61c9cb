"""Dynamics of the closed chain: inverse dynamics with passive joints, the CS spring law,
constrained forward simulation and the independent Lagrange model."""

"""The study's swing-leg torque study."""

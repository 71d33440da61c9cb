"""Exports for other engines: MJCF for MuJoCo."""

"""The meshcat viewer: the animation of a leg and its loopback-only server."""

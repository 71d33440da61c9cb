"""Spring design: the fixed-geometry ``(k, F0)`` problem, the CS pin position through the
CasADi mirror, and the study that samples a gait and runs them."""

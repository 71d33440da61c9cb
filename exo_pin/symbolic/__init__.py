"""The CasADi mirror of a Pinocchio model and its batching and C code generation."""

"""Measured gait: readers, the gait cycle and the study's Fourier fit (eq. 21)."""

"""Simulator: true geometry, sensors and the closed loop around qpctl."""

"""Blends of the user's and the robot's commands: analytic (thesis) forms."""

"""Faults raised inside a tick. The controller catches them: nothing leaves the control loop."""


class Unsafe(Exception):
    """A part cannot give a trusted command this tick; the controller answers with the safe
    command (decelerate within the limits) and the exception's text as the fault."""

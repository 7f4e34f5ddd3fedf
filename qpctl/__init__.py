"""qpctl: the shared-control core (pure math: numpy, no files, no clocks).

Equation numbers such as (4.7) refer to the thesis in ``shared/reference``.
"""

"""Task terms: each gives, per tick, the rows of one :class:`qpctl.task.Task` with its priority
level, from the observation (or from a memory the observation feeds), and says when its input is
lost. The QP forms stack them by level; the analytic blends read the same quantities.

* :mod:`.base`: :class:`Rows`, what a term gives;
* :mod:`.walls`: corridor walls, from the features or from the remembered corridor pose;
* :mod:`.doorposts`: a barrier on each doorpost seen or remembered;
* :mod:`.people`: people's intimate zones (5.2, Hall);
* :mod:`.group`: group joining's barriers (laser obstacle points, intimate zones, the O-space) and its stack (6.4-6.5);
* :mod:`.features`: the corridor features, their fade, Jacobian, activations and intervals.
"""

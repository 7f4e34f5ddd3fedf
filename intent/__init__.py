"""intent: short-term goal prediction (7.2) and user-model learning. May import ``qpctl``.

* ``base``: the ``GoalPredictor`` protocol, ``ShortTermGoal``, ``Surroundings``, ``FreeSpace``;
* ``goals``: the Bayesian short-term goal predictor of 7.2.2 / 8.5.2 ((7.1)-(7.5), (8.1)-(8.7));
* ``hindsight``: the shared-autonomy baseline (hindsight-optimisation predictor, policy blending);
* ``irl``: max-ent IRL of C_U = theta^T f (8.5.2) and learned frequent goals (7.2.2);
* ``joystick_data``: the real WHILL joystick traces the user model is fitted to.
"""

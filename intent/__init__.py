"""intent: short-term goal prediction (7.2) and user-model learning. May import ``qpctl``."""

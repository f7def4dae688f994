"""The assistance role: the handheld robot acts on the predicted intent (see :mod:`assist.policy`)."""

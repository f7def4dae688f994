"""Shared test set-up. Helpers live in the ``tests.support`` package (pytest puts the repository
on the path: ``pythonpath`` in ``pyproject.toml``)."""

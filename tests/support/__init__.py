"""Helpers shared by the tests: sessions, roles, samples, test data, hostile files, certificates,
CPU load and a synthetic study (importable as ``tests.support.X``: pytest puts the repository on
the path, see ``pythonpath`` in ``pyproject.toml``)."""

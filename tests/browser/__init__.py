"""Browser tests of the editor (a package, so its conftest does not shadow tests/conftest.py)."""

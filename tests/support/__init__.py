"""Helpers shared by the test modules: small worlds and studies, and the module flights that
``tests/conftest.py`` makes for the ``flight`` fixture."""

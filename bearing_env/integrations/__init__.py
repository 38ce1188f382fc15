"""Adapters to other libraries (each needs its own extra; nothing here is imported by ``import bearing_env``)."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest
from hypothesis import settings

# the integration tier (make test runs it, make check does not): whole files that start processes (follower
# sandboxes, fresh interpreters, pip), a browser or other libraries' runners; single tests are marked in place
INTEGRATION_FILES = {
    "test_cheats.py",
    "test_docs.py",
    "test_html.py",
    "test_reliability.py",
    "test_imports.py",
    "test_speed_scripts.py",
    "test_cpu_independence.py",
    "test_marl.py",
    "test_torchrl.py",
    "test_rllib.py",
    "test_benchmarl.py",
    "test_executors.py",
    "test_studies.py",
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.name in INTEGRATION_FILES:
            item.add_marker(pytest.mark.integration)


settings.register_profile("ci", max_examples=60, deadline=None)
settings.load_profile("ci")

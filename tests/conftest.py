import os
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "applications"))


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: validation runs CI skips (run with -m slow)")


def pytest_collection_modifyitems(config, items):
    if config.getoption("-m"):
        return
    skip = pytest.mark.skip(reason="slow validation run; use -m slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)

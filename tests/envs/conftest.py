import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TEST_RUDDER = str(Path(__file__).with_name("data") / "rudder_3x3.toml")


@pytest.fixture(scope="session")
def example():
    """examples/fuzzy_policy.py as a module."""
    spec = importlib.util.spec_from_file_location("fuzzy_policy_example",
                                                  ROOT / "examples" / "fuzzy_policy.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture
def test_rudder():
    return TEST_RUDDER

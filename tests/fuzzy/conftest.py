from pathlib import Path

import pytest

from floats.fuzzy import load_system

DATA = Path(__file__).parent / "data"
VECTORS = Path(__file__).parent.parent / "data" / "fuzzy_engine_vectors.json"


@pytest.fixture(scope="session")
def reference_system():
    return load_system(DATA / "reference_pd.toml")


@pytest.fixture(scope="session")
def vectors():
    import json

    return json.loads(VECTORS.read_text())

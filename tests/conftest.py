import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(scope="session")
def g1():
    import momentum_wbc

    return momentum_wbc.load_robot("g1")


@pytest.fixture(scope="session")
def talos():
    import momentum_wbc

    return momentum_wbc.load_robot("talos")

import os

import pytest

#: How many random cases the sweeps run; CI runs a few thousand, ``SCARACTL_SWEEP=10000`` more.
SWEEP = int(os.environ.get("SCARACTL_SWEEP", "2000"))


@pytest.fixture
def sweep_count() -> int:
    return SWEEP

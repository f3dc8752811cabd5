import os

import pytest
from hypothesis import settings

#: The property tests run derandomized (the same examples on every run and machine, no example
#: database), so a failure in CI is reproduced by running the suite again;
#: ``SCARACTL_HYPOTHESIS=explore`` draws new examples (and keeps failures in .hypothesis/).
settings.register_profile("repeatable", derandomize=True, database=None, print_blob=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("SCARACTL_HYPOTHESIS", "repeatable"))

#: How many random cases the sweeps run; CI runs a few thousand, ``SCARACTL_SWEEP=10000`` more.
SWEEP = int(os.environ.get("SCARACTL_SWEEP", "2000"))


@pytest.fixture
def sweep_count() -> int:
    return SWEEP

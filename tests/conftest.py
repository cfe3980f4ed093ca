import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
sys.path.insert(0, str(Path(__file__).parent))


import pytest  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    """Figures that a test (or a CLI command it runs) leaves open are closed after it."""
    yield
    import matplotlib.pyplot as plt

    plt.close("all")

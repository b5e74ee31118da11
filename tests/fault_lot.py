"""The faulty example lot of data/examples/inspection/plant_faults.py, importable by the tests."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "data" / "examples" / "inspection"))

from plant_faults import (BIG_PIN_REDUCER, PITCH_DISK, PITCH_REDUCER, SMALL_PINS_REDUCER,  # noqa: E402,F401
                          make_fault_lot)

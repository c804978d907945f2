"""tests/ on the import path, for the hand-made fleet plan (tests/fleet_hand.py) of the fleet flight tests."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

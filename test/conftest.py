"""Cross-package tests: make the helpers in this folder (netns.py, ...) importable."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

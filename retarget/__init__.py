"""Capture -> HumanMotion -> robot joint targets; the public API."""

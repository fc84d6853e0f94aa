"""Grounding: what the scan itself says about each decoded object and relationship."""

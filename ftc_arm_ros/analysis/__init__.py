"""Offline analysis: the paper's reference rows and text tables (plots live in their own module)."""

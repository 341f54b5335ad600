"""Commented example specs, installed with emmd so that ``--spec NAME`` finds them by name."""

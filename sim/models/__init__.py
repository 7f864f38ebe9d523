"""Bundled MJCF models (package data)."""

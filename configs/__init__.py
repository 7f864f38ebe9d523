"""Bundled robot configs and example animations (package data: robots/*.yaml, animations/*)."""

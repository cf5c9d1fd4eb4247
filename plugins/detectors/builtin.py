"""Imports the built-in plugins so that they register themselves."""

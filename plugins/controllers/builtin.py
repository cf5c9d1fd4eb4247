"""Imports the built-in plugins so that they register themselves."""

from plugins.controllers import ftc1, ftc2, inner_model, inner_model_l1, jump_comp, multi, pd

__all__ = ["ftc1", "ftc2", "inner_model", "inner_model_l1", "jump_comp", "multi", "pd"]

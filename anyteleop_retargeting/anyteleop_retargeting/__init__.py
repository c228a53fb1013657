"""Optimisation-based retargeting of the human hand onto any robot hand."""

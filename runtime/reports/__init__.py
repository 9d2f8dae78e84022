"""Figures and reports of runs and studies."""

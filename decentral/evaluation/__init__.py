"""Evaluation of trained runs: deterministic episodes, summary statistics, figures and video."""

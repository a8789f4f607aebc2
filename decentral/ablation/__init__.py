"""Ablations: variants of a base config trained over seeds, aggregated into a table and a plot."""

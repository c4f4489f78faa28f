"""Numerical studies of a force law's properties, one per module: what the tests and notebooks assert.

Each function builds its runs from the shipped scenarios, returns typed results, and prints nothing.
"""

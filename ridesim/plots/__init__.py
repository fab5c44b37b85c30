"""Plots a vehicle engineer expects, one module per kind of result (run, sweep, linear,
optimisation); they read results and never import the code that made them."""

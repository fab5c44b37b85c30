"""Simulation: run settings, the run plan, tyre couplings (a registry of peer modules), simulate."""

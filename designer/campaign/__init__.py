"""Campaigns over designs and settings: compare, sweeps on Dask, the heuristic's best weights."""

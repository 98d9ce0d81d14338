"""Parameter and robustness campaigns: case specifications and their execution on Dask."""

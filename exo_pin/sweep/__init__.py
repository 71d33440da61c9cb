"""Design sweeps: grids and Latin hypercubes over the parameter file, across many gaits, on Dask
distributed (a local cluster by default, or an existing one given by its address)."""

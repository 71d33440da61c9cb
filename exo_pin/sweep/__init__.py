"""Design sweeps: grids and Latin hypercubes over the parameter file, across many gaits, on Dask
distributed (a local cluster by default, an existing one with ``--scheduler``)."""

"""Running a config: the plan, one task as events, where tasks run (here, processes, Dask), the one writer, sweeps."""

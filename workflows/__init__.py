"""Archive reprocessing: the Prefect flow and the Dask execution engine under it."""

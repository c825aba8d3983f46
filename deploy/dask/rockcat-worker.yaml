# Dask configuration for hand-started `dask worker` processes that run rockcat scenes:
#   DASK_CONFIG=/path/to/rockcat/deploy/dask dask worker tcp://scheduler:8786 ...
# Dask's default MALLOC_TRIM_THRESHOLD_=65536 also fixes glibc's mmap threshold, so every
# large array of a scene is mapped and unmapped anew; unset, glibc recycles them as in a
# plain process (rockcat run's own LocalCluster does the same).
distributed:
  nanny:
    pre-spawn-environ:
      MALLOC_TRIM_THRESHOLD_: null
